#pragma once
// Command shaping of the scan cycle: what stands between what a phase asks for and what is
// sent to the arm. Free functions of their inputs (the force command's interpolation filter is
// passed in), so that tests can call them without an arm. Each returns the shaped value and
// the (non-stopping) safety events it raised this cycle, for the runner to note in this order:
//
//   1. project_into_workspace: the task-position target, phantom frame, clamped into the
//      workspace box                                  -> kWorkspaceProjection (distance moved)
//   2. shape_force_command: the desired force magnitude saturated at force_cap_N
//                                                     -> kForceCommandSaturated (target, cap)
//      and interpolated by the jerk-limited force filter (rate, acceleration, jerk); the goal
//      is the filter's position, again no more than the cap.
//   3. soft_velocity_limit: above soft_velocity_fraction of the URDF velocity limit a joint
//      gets viscous braking soft_velocity_damping_Nms * excess against its motion (before the
//      hard stop at joint_velocity_fraction, see scan/sensor_checks.h).
//   4. saturate_torque: |tau_i| clamped at torque_fraction * effort  -> kTorqueSaturated (joint)
//
// shape_torque is 3 then 4, applied to the law's torque.
#include <array>

#include <Eigen/Core>

#include "control/trajectory_generator.h"
#include "scan/safety.h"
#include "scan/scan_config.h"

namespace robus::scan {

// The events one shaping step raised (fixed capacity, one per joint at most: nothing allocates).
class ShapingEvents {
 public:
  static constexpr int kCapacity = 7;
  void add(const SafetyEvent& e) {
    if (count_ < kCapacity) events_[count_++] = e;
  }
  int size() const { return count_; }
  bool empty() const { return count_ == 0; }
  const SafetyEvent* begin() const { return events_.data(); }
  const SafetyEvent* end() const { return events_.data() + count_; }
  const SafetyEvent& operator[](int i) const { return events_[i]; }

 private:
  std::array<SafetyEvent, kCapacity> events_{};
  int count_ = 0;
};

struct ShapedTarget {
  Eigen::Vector3d position_ph = Eigen::Vector3d::Zero();  // inside the workspace box (phantom frame)
  ShapingEvents events;
};
// A target farther than 1e-9 m outside the box is replaced by its projection (clamped per axis).
ShapedTarget project_into_workspace(const Eigen::Vector3d& target_ph, const SafetyLimits& limits, double t);

struct ShapedForce {
  double goal_N = 0.0;  // the desired force magnitude along n for the law
  ShapingEvents events;
};
// One cycle of the force command in contact: the target saturated at the cap, the filter
// updated toward it, the goal min(filter, cap).
ShapedForce shape_force_command(double target_N, control::JerkLimitedFilter<1>& filter, const SafetyLimits& limits,
                                double t);

// Viscous braking of the excess joint speed above the soft limit (no event: it is not a limit
// met but the approach to one).
void soft_velocity_limit(control::Vector7d& tau, const control::Vector7d& dq, const JointCaps& caps,
                         const SafetyLimits& limits);

struct ShapedTorque {
  control::Vector7d torque = control::Vector7d::Zero();
  ShapingEvents events;
};
ShapedTorque saturate_torque(const control::Vector7d& tau, const JointCaps& caps, double t);
// soft_velocity_limit then saturate_torque.
ShapedTorque shape_torque(const control::Vector7d& tau_law, const control::Vector7d& dq, const JointCaps& caps,
                          const SafetyLimits& limits, double t);

}  // namespace robus::scan
