#pragma once
// Tracking errors of the follow phase, per phantom axis: the motion-space position error and
// the orientation error every follow cycle; the force-space error against the law's desired
// force (after modulation) and against the reference's nominal force (capped) every follow
// cycle in contact where the reference is in contact too. finish() gives mean and 95th
// percentile of the absolute values.
//
// The samples are floats, reserved for the reference's duration before the loop starts, so
// that the cycle allocates nothing.
#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "control/robot_model.h"
#include "control/unified_controller.h"
#include "scan/phantom_frame.h"
#include "scan/reference_trajectory.h"

namespace robus::scan {

// Per-axis (phantom x, y, z) error statistics of the follow phase.
struct AxisStatistics {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d p95 = Eigen::Vector3d::Zero();
  std::size_t samples = 0;
};

// The projected errors of one follow cycle, phantom axes, signed: the motion-space position
// error (m) and orientation error (deg); the force-space error against the law's desired force
// and against the reference's nominal force (capped), N, when both the scan and the reference
// are in contact (in_contact false and the force errors NaN otherwise).
struct TrackingErrors {
  Eigen::Vector3d position_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d orientation_deg = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d force_N = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d force_nominal_N = Eigen::Vector3d::Constant(NAN);
  bool in_contact = false;
  // All NaN: the value recorded outside the follow phase.
  static TrackingErrors none() { return TrackingErrors{}; }
};

// The errors of one cycle: the task state `data`, the task specification, the reference sample,
// the sensed force f_s and the law's desired force (base frame), the contact normal n_b (base),
// the force cap.
TrackingErrors tracking_errors(const control::RobotData& data, const control::TaskSpecification& spec,
                               const ReferenceSample& ref, const Eigen::Vector3d& f_s,
                               const Eigen::Vector3d& desired_force, const Eigen::Vector3d& n_b,
                               const PhantomFrame& frame, double force_cap_N);

class TrackingStatistics {
 public:
  // Room for `samples` follow cycles per series.
  void reserve(std::size_t samples);
  // One follow cycle's errors (tracking_errors()); the force errors count only in contact.
  void add(const TrackingErrors& errors);
  // Mean and p95 of each series (reorders the samples).
  void finish(AxisStatistics& position_m, AxisStatistics& orientation_deg, AxisStatistics& force_N,
              AxisStatistics& force_nominal_N);

 private:
  std::vector<float> err_pos_[3], err_ori_[3], err_force_[3], err_nominal_[3];
};

// Mean and p95 (the ceil(0.95 n)-th smallest) per axis of absolute values; reorders them.
void finish_statistics(std::vector<float>* abs_values, AxisStatistics& statistics);

}  // namespace robus::scan
