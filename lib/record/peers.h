#pragma once
// Protocol peers on loopback, for tests, benchmarks and `record-freehand --simulate`:
// - RdtSensorPeer speaks ATI Net F/T RDT over UDP (start/stop/bias requests, 36-byte records at
//   a fixed rate);
// - IgtlServerPeer is an OpenIGTLink server (messages packed by libopenigtlink) sending TRANSFORM
//   or TDATA poses and IMAGE frames, the way a PLUS server does.
// Both can inject faults: garbage datagrams/bytes, wrong message types, lost samples, a sensor
// that stops for a while, a connection that drops.
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>

namespace robus::record {

struct RdtPeerOptions {
  int port = 0;                        // 0 = any free port (see port())
  double rate_hz = 1000.0;
  double counts_per_force = 1000000.0;
  double counts_per_torque = 1000000.0;
  int garbage_every = 0;               // send a malformed datagram after every N records (0 = never)
  int skip_every = 0;                  // drop every N-th record (a lost packet; 0 = never)
  double pause_at_s = -1.0;            // stop sending at this time after the first start ...
  double pause_for_s = 0.0;            // ... for this long (a sensor that stops, then comes back)
  bool keep_send_log = false;          // remember (rdt_sequence, wall-clock send time)
  // Time zero of the wrench function; default: the first start request. A shared epoch keeps
  // the F/T and tracker peers of one simulated exam in step.
  std::chrono::steady_clock::time_point epoch{};
};

// Load on the sensor (Fx Fy Fz N, Tx Ty Tz N m) at `t` seconds after the epoch (t < 0: before it).
using WrenchFunction = std::function<std::array<double, 6>(double t)>;

class RdtSensorPeer {
 public:
  RdtSensorPeer(const RdtPeerOptions& options, WrenchFunction wrench);
  ~RdtSensorPeer();
  int port() const { return port_; }
  std::uint64_t sent() const { return sent_.load(); }
  std::vector<std::pair<std::uint32_t, double>> send_log() const;
  void stop();

 private:
  void run();
  RdtPeerOptions o_;
  WrenchFunction wrench_;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> sent_{0};
  mutable std::mutex log_mutex_;
  std::vector<std::pair<std::uint32_t, double>> log_;
  std::thread thread_;
};

struct IgtlPeerOptions {
  int port = 0;                        // 0 = any free port
  double pose_rate_hz = 120.0;
  std::string pose_name = "ProbeToTracker";
  bool use_tdata = false;              // TDATA (Slicer/PLUS tracking data) instead of TRANSFORM
  double image_rate_hz = 0.0;          // 0 = no images
  int image_width = 640, image_height = 480;
  double image_spacing_mm = 0.2;
  std::string image_name = "Image_Reference";
  bool send_status_messages = false;   // interleave STATUS messages (a type the recorder skips)
  double garbage_at_s = -1.0;          // write a burst of junk bytes at this time (corrupts the stream)
  double drop_connection_at_s = -1.0;  // close the connection at this time (the client must reconnect)
  bool corrupt_crc_every_100 = false;  // flip a body byte in every 100th TRANSFORM (CRC mismatch)
  std::chrono::steady_clock::time_point epoch{};  // time zero; default: the first connection
  // When set and false for a frame's time, that frame is not sent (a scanner that stops
  // streaming, arm-sim's image-loss fault).
  std::function<bool(double t)> image_gate;
};

// Marker pose in the tracker frame (m) at time t; nullopt = not visible (nothing is sent).
using PoseFunction = std::function<std::optional<Eigen::Isometry3d>(double t)>;
// Fills height x width grey pixels for frame k at time t.
using ImageFunction = std::function<void(double t, std::uint64_t k, std::uint8_t* pixels)>;

class IgtlServerPeer {
 public:
  IgtlServerPeer(const IgtlPeerOptions& options, PoseFunction pose, ImageFunction image = {});
  ~IgtlServerPeer();
  int port() const { return port_; }
  std::uint64_t poses_sent() const { return poses_sent_.load(); }
  std::uint64_t images_sent() const { return images_sent_.load(); }
  void stop();

 private:
  void run();
  bool serve(int client, std::chrono::steady_clock::time_point t0, bool& dropped_once, bool& garbage_once);
  IgtlPeerOptions o_;
  PoseFunction pose_;
  ImageFunction image_;
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> poses_sent_{0}, images_sent_{0};
  std::thread thread_;
};

}  // namespace robus::record
