#pragma once
// Ultrasound frames from an OpenCV capture: a device index ("0" = /dev/video0, e.g. a frame
// grabber on the scanner's video output), a device path, or a video file (played at its own
// frame rate). Frames are converted to 8-bit grey. Pixel spacing comes from the calibration.
#include <string>

#include "record/source.h"

namespace robus::record {

struct OpenCvSourceOptions {
  std::string device;     // index, /dev/videoN or a file
  double file_fps = 0.0;  // 0 = the file's own rate
};

class OpenCvImageSource {
 public:
  // Opens the capture now so a bad device is a usage error before recording starts.
  explicit OpenCvImageSource(const OpenCvSourceOptions& options);
  ~OpenCvImageSource();
  void run(const RecordingContext& ctx, StreamCounters& counters);

 private:
  OpenCvSourceOptions o_;
  struct Impl;
  Impl* impl_ = nullptr;
  bool is_file_ = false;
};

}  // namespace robus::record
