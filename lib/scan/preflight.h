#pragma once
// Checks a scan before the arm moves (exit 2 on failure): every reference pose, the stand-off
// above the first one and the retraction above the last one lie inside the workspace and are
// reachable by inverse kinematics with the joints inside their limits by the planning margin.
// The joint configurations are resolved along the whole path at once (control/path_redundancy):
// one chain on one branch of the arm's redundancy that keeps away from the joint limits. They
// become the posture of the controller's null-space task, so the arm keeps to that chain.
#include <string>
#include <vector>

#include "control/path_redundancy.h"
#include "control/robot_model.h"
#include "scan/reference_trajectory.h"
#include "scan/scan_config.h"

namespace robus::scan {

struct PostureSample {
  double t = 0.0;
  control::Vector7d q = control::Vector7d::Zero();
};

struct PreflightResult {
  std::vector<PostureSample> postures;   // along the reference, t increasing
  control::Vector7d start_q = control::Vector7d::Zero();  // at the stand-off pose
  // The runner reaches the stand-off from above: this height (phantom y, m) clears every
  // reference pose by the configured clearance, and clearance_q is the configuration there.
  double clearance_y_m = 0.0;
  control::Vector7d clearance_q = control::Vector7d::Zero();
  double worst_position_error_m = 0.0;
  double worst_orientation_error_rad = 0.0;
  double min_joint_margin_rad = 0.0;     // closest approach of a posture to a joint limit
  int poses_checked = 0;
  double max_posture_step_rad = 0.0;  // largest joint change between consecutive postures
  double max_posture_step_t = 0.0;    // where it is (s)
  // Steps where no chain on one branch was found (the arm would have to reconfigure there).
  int branch_changes = 0;
  std::string first_branch_change;    // which pose, e.g. "pose 412"
  double first_branch_change_t = 0.0;
};

struct PreflightOptions {
  double sample_spacing_m = 0.005;   // check a pose at least every 5 mm of travel ...
  double sample_interval_s = 0.5;    // ... and every 0.5 s
  double position_tolerance_m = 1e-3;
  double orientation_tolerance_rad = 0.5 * M_PI / 180.0;
  // Candidates, links and costs of the redundancy resolution (its ik tolerances and margin are
  // set from the options above and the configuration's planning margin).
  control::PathRedundancyOptions redundancy;
};

// Throws InputError(reference.input, ...) naming the first pose that fails.
PreflightResult preflight(const control::RobotModel& model, const ReferenceTrajectory& reference,
                          const ScanConfig& config, const control::Vector7d& q_now,
                          const PreflightOptions& options = {});

// Posture at t (linear interpolation, clamped), cursor for O(1) increasing t.
control::Vector7d posture_at(const std::vector<PostureSample>& postures, double t, std::size_t& cursor);

}  // namespace robus::scan
