#pragma once
// Watching a scan while it runs: the runner's recording step hands every recorded sample and
// every new ultrasound frame, with the probe pose in the robot base frame, to an observer (e.g.
// execute-scan's live OpenIGTLink server, record/igtl_live_server.h). The calls come from the
// control cycle: an observer must return at once, never block (no socket, no lock it may wait
// on) and never allocate; it copies what it keeps.
#include <Eigen/Geometry>

#include "arm/image_source.h"

namespace robus::scan {

class ScanObserver {
 public:
  virtual ~ScanObserver() = default;
  // A recorded sample (at the record rate): arm time t (s), the probe face frame in the base frame (m).
  virtual void on_sample(double t, const Eigen::Isometry3d& probe_in_base) = 0;
  // A new frame of the image source (pixels valid during the call only) and the probe pose of
  // the cycle it was picked up in.
  virtual void on_frame(const arm::UltrasoundFrame& frame, const Eigen::Isometry3d& probe_in_base) = 0;
};

}  // namespace robus::scan
