#pragma once
// A simulated arm recording through given poses, for tools that take the robot's poses from a
// session (hand-eye --session): the arm stops at no pose but passes each one, at time view_t[i],
// in the middle of a straight, constant-speed pass (position linear, rotation by slerp, `pass_m`
// and `pass_deg` either side over 2 * pass_half_s), with transits between the passes, sampled at
// `rate_hz`. The view times fall between samples (offset_s past a sample), so a reader must
// interpolate; two samples straddling a view time lie on its pass, so linear + slerp
// interpolation gives the view's pose exactly. Deterministic.
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "io/session.h"

namespace robus::sim {

struct ArmRecordingOptions {
  double rate_hz = 100.0;
  double start_s = 1.0;        // the first view's time (less offset_s)
  double spacing_s = 1.5;      // between views
  double pass_half_s = 0.2;
  double pass_m = 0.03;        // the pass's distance either side of the view pose
  double pass_deg = 3.0;       // and its rotation
  double offset_s = 0.0043;    // of each view time past a sample
  double tail_s = 1.0;         // recorded after the last view
  std::string frame = "phantom";  // the pose stream's frame and body
  std::string body = "probe";
};

struct ArmRecording {
  io::Session session;         // probe_pose only, every sample valid
  std::vector<double> view_t;  // s, when the arm is at each given pose
};

// UsageError for no poses or nonsensical options.
ArmRecording record_arm_through(const std::vector<Eigen::Isometry3d>& poses, const ArmRecordingOptions& options = {});

}  // namespace robus::sim
