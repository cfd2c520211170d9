#pragma once
// Where the ultrasound frames of a scan come from, apart from the arm that moves the probe: the
// simulated probe of the simulated bench (lib/sim/simulated_arm.h implements both), or a
// scanner, e.g. through a PLUS server over OpenIGTLink. The scan runner polls the newest frame
// once per cycle and records it with the robot streams.
#include <Eigen/Core>
#include <cstdint>

namespace robus::arm {

// The newest ultrasound frame of a source. Non-owning: the pixels stay valid until the source's
// next frame (for the simulated probe: the arm's next wait_cycle()).
struct UltrasoundFrame {
  double t = -1.0;                 // s, acquisition time on the arm's (the controller's) clock
  std::uint64_t index = 0;         // increases by one per new frame
  int width = 0, height = 0;
  const std::uint8_t* pixels = nullptr;  // height x width, row-major, 8-bit
  double spacing_x_m = 0.0, spacing_y_m = 0.0;
  // (col * spacing_x, row * spacing_y, 0, 1) -> probe frame (m).
  Eigen::Matrix4d image_to_probe = Eigen::Matrix4d::Identity();
};

// What a source announces before the scan, so that the recording reserves its buffers up front
// and the cycle allocates nothing: no stream, or frames of this size at about this rate.
struct UltrasoundStreamInfo {
  bool present = false;
  double rate_hz = 0.0;
  int width = 0, height = 0;
};

class ImageSource {
 public:
  virtual ~ImageSource() = default;
  virtual UltrasoundStreamInfo stream_info() const = 0;
  // The newest frame (false: none yet).
  virtual bool latest(UltrasoundFrame& frame) const = 0;
};

}  // namespace robus::arm
