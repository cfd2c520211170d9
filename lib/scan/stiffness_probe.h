#pragma once
// measure_stiffness: touch one surface point with the arm and fit its linear stiffness — the
// primitive behind the paper's rib delineation ("Refining Vision-based Ultrasound Paths with
// Touch"). The probe approaches the point along its normal until contact, the desired force
// follows a ramp from `force_start_N` to `force_end_N`, the displacement along the normal comes
// from the robot's kinematics, a least-squares line F = k d + c gives k and its R^2, then the
// probe retracts. It is a short scan of the runner (same phases, same safety layer), so it
// runs unchanged on any arm behind arm::Arm.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "arm/arm_interface.h"
#include "control/robot_model.h"
#include "ribs/stiffness_measurement.h"
#include "scan/scan_config.h"

namespace robus::scan {

struct StiffnessProbeOptions {
  double force_start_N = 3.0;     // the ramp of the desired force ...
  double force_end_N = 10.0;
  double ramp_s = 2.0;            // ... over this time
  double hold_s = 0.3;            // held still at the start before the ramp
  double min_r2 = 0.9;            // a worse linear fit is a failed (non-monotonic) measurement
  double min_displacement_m = 5e-4;  // the ramp must move the probe at least this far
};

// The result of a touch is the rib delineation's input type (lib/ribs): the sensing implements
// what the algorithm asks for.
using ribs::StiffnessMeasurement;
using ribs::StiffnessStatus;

// Touch `point` (phantom frame) along `normal` (outward skin normal, phantom frame) with the
// probe array along `array_axis` (projected). Never throws for a failed touch: the status says
// what happened. Throws InputError only for invalid arguments.
StiffnessMeasurement measure_stiffness(const control::RobotModel& model, arm::Arm& arm, const ScanConfig& config,
                                       const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                                       const Eigen::Vector3d& array_axis, const StiffnessProbeOptions& options = {});

}  // namespace robus::scan
