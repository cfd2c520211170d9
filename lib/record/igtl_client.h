#pragma once
// OpenIGTLink client for a PLUS server or 3D Slicer (default port 18944): TRANSFORM and TDATA
// messages give the tracked marker pose (translation in the tracker's units, mm for PLUS), IMAGE
// messages give ultrasound frames. Messages are read by record/igtl_reader.h and unpacked by
// Debian's libopenigtlink (CRC-64 checked); the socket is our own so timeouts, reconnection and garbage handling stay under
// control. Messages of other types or names are skipped and counted; a corrupt stream (bad
// CRC, impossible header) is counted and the connection is re-established.
#include <string>

#include "record/source.h"

namespace robus::record {

inline constexpr int kIgtlPort = 18944;

struct IgtlOptions {
  std::string host = "127.0.0.1";
  int port = kIgtlPort;
  std::string probe_name = "ProbeToTracker";  // TRANSFORM device name / TDATA element name
  bool record_pose = true;
  bool record_images = false;
  std::string image_name;                     // "" = any IMAGE device name
};

// Parses "igtl://HOST[:PORT]" given to `option` (named in the message). UsageError when malformed.
IgtlOptions parse_igtl_url(const std::string& url, const std::string& option = "--tracker");

class IgtlClient {
 public:
  explicit IgtlClient(const IgtlOptions& options) : o_(options) {}
  // Connects (and reconnects) until ctx.stop, journaling poses and images.
  void run(const RecordingContext& ctx, StreamCounters& pose_counters, StreamCounters& image_counters);

 private:
  // One connection; returns when it breaks or on stop.
  void session(int fd, const RecordingContext& ctx, StreamCounters& pc, StreamCounters& ic);
  IgtlOptions o_;
};

}  // namespace robus::record
