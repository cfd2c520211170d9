#pragma once
// The ultrasound frames of a scan from an OpenIGTLink server (PLUS, a scanner's own server), as
// an arm::ImageSource for the scan runner (`execute-scan --images igtl://HOST[:PORT]`).
//
// A receive thread connects (and reconnects, like the recording client), reads IMAGE messages
// with record/igtl_reader.h and copies each 8-bit grey 2-D frame of the announced size into a
// triple buffer: the control thread's latest() swaps in the newest complete frame with one
// atomic exchange, so it never waits for the receive thread and never allocates. Frames are
// stamped on the controller's clock (options.now, read on the receive thread when the message
// arrives), numbered from 1, their spacing taken from the IMAGE (mm -> m).
//
// The IMAGE's own orientation/origin matrix is not used: the frame is placed on the probe by
// options.image_to_probe, the image-to-probe calibration (default identity), which the tool
// building the source takes from the scan configuration or its options (the scan
// configuration has no such field yet). PLUS's ImageToProbe maps pixels to mm with the
// spacing folded in: here the spacing comes from the IMAGE, so give its rotation (columns
// normalised) and its translation in m. Configure PLUS to send the image in its own frame
// (e.g. device Image_Image) so that it carries no tracker pose.
//
// The recording reserves its buffers from stream_info(), which announces options.rate_hz and
// options.width x height before anything arrives: frames of another size, or not 8-bit grey
// 2-D, are counted (skipped) and never reach the scan.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "arm/image_source.h"
#include "record/igtl_client.h"

namespace robus::record {

struct IgtlImageOptions {
  std::string host = "127.0.0.1";
  int port = kIgtlPort;
  std::string image_name;             // IMAGE device name to take; "" = any
  double rate_hz = 30.0;              // announced frame rate (sizes the recording)
  int width = 640, height = 480;      // announced frame size; other sizes are skipped
  Eigen::Matrix4d image_to_probe = Eigen::Matrix4d::Identity();  // (col*sx, row*sy, 0, 1) -> probe (m)
  std::function<double()> now;        // the controller's clock (s); required
};

// "WxH" (e.g. 640x480) given to `option`; UsageError when malformed or not positive.
std::pair<int, int> parse_image_size(const std::string& text, const std::string& option);

// Options from "igtl://HOST[:PORT]" given to `option`; UsageError when malformed.
IgtlImageOptions parse_igtl_image_url(const std::string& url, const std::string& option = "--images");

struct IgtlImageCounters {
  std::atomic<std::uint64_t> frames{0};      // accepted into the buffer
  std::atomic<std::uint64_t> skipped{0};     // IMAGEs of another size or pixel type
  std::atomic<std::uint64_t> unexpected{0};  // other messages, other device names
  std::atomic<std::uint64_t> garbage{0};     // bad CRC, broken headers
  std::atomic<std::uint64_t> reconnects{0};  // connections made again after a loss
  nlohmann::json to_json() const;
};

class IgtlImageSource : public arm::ImageSource {
 public:
  // Starts the receive thread. UsageError for options that cannot work (size, rate, no clock).
  explicit IgtlImageSource(const IgtlImageOptions& options);
  ~IgtlImageSource() override;
  IgtlImageSource(const IgtlImageSource&) = delete;
  IgtlImageSource& operator=(const IgtlImageSource&) = delete;

  arm::UltrasoundStreamInfo stream_info() const override;
  // The newest frame. One caller thread (the control thread); the pixels stay valid until its
  // next call of latest().
  bool latest(arm::UltrasoundFrame& frame) const override;

  const IgtlImageCounters& counters() const { return counters_; }
  bool connected() const { return connected_.load(); }
  // Ends the receive thread (also done by the destructor).
  void stop();

 private:
  struct Slot {
    std::vector<std::uint8_t> pixels;  // width * height, allocated once
    double t = -1.0;
    std::uint64_t index = 0;           // 0: never written
    double spacing_x_m = 0.0, spacing_y_m = 0.0;
  };
  void run();
  void session(int fd, bool& reported_bad_size);
  // The receive thread hands its filled slot over and takes the one it replaces.
  void publish();

  IgtlImageOptions o_;
  IgtlImageCounters counters_;
  std::array<Slot, 3> slots_;
  // Triple buffer: bits 0-1 the slot last handed over, bit 2 set while the reader has not taken it.
  mutable std::atomic<unsigned> shared_;
  int back_ = 0;                 // receive thread's slot
  mutable int front_ = 1;        // latest()'s slot
  std::uint64_t next_index_ = 1;
  std::atomic<bool> stop_{false};
  std::atomic<bool> connected_{false};
  std::thread thread_;
};

}  // namespace robus::record
