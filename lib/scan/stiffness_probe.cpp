#include "scan/stiffness_probe.h"

#include <cmath>

#include "core/errors.h"
#include "core/log.h"
#include "scan/brake.h"
#include "scan/preflight.h"
#include "scan/reference_trajectory.h"
#include "scan/scan_runner.h"

namespace robus::scan {

StiffnessMeasurement measure_stiffness(const control::RobotModel& model, arm::Arm& arm, const ScanConfig& config,
                                       const Eigen::Vector3d& point, const Eigen::Vector3d& normal_in,
                                       const Eigen::Vector3d& array_axis, const StiffnessProbeOptions& o) {
  if (!point.allFinite() || !normal_in.allFinite() || normal_in.norm() < 1e-9 || !array_axis.allFinite())
    throw InputError("<stiffness probe>", "point and normal must be finite, the normal non-zero");
  if (!(o.force_end_N > o.force_start_N && o.force_start_N > 0.0 && o.ramp_s > 0.0))
    throw InputError("<stiffness probe>", "the force ramp must rise from a positive start");
  StiffnessMeasurement m;
  m.point = point;
  // Probe frame: z along the outward normal (toward the probe's tail), x along the array.
  const Eigen::Vector3d z = normal_in.normalized();
  Eigen::Vector3d x = array_axis - array_axis.dot(z) * z;
  if (x.norm() < 1e-6) x = z.unitOrthogonal();
  x.normalize();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  const Eigen::Quaterniond q(R);
  // The reference: hold at the point, then the force ramp, as a two-leg "path" in place.
  ReferenceTrajectory ref;
  ref.source = "path";
  ref.input = "<stiffness probe>";
  const double t_end = o.hold_s + o.ramp_s;
  for (double t : {0.0, o.hold_s, t_end}) {
    ReferenceSample s;
    s.t = t;
    s.position = point;
    s.orientation = q;
    s.normal = -z;
    s.force_N = t <= o.hold_s ? o.force_start_N : o.force_end_N;
    s.contact = true;
    ref.samples.push_back(s);
  }
  ScanConfig c = config;
  c.modulation.beta = 0.0;           // a stiffness probe holds its point: no modulation
  c.record_rate_hz = 1000.0;
  c.safety.force_rate_N_per_s = std::max(c.safety.force_rate_N_per_s, 2.0 * (o.force_end_N - o.force_start_N) / o.ramp_s);
  // A touch starts from rest. After a stop (a force limit, say) the arm may still be moving:
  // brake it first, and refuse to move if it does not come to rest.
  {
    control::RobotData data = model.make_data();
    if (!brake_to_rest(model, data, arm)) {
      m.status = StiffnessStatus::kSafetyStop;
      m.detail = "the arm did not come to rest before the touch (joint speed " +
                 std::to_string(arm.joint_state().dq.norm()) + " rad/s)";
      return m;
    }
  }
  PreflightResult pre;
  try {
    pre = preflight(model, ref, c, arm.joint_state().q);
  } catch (const InputError& e) {
    m.status = StiffnessStatus::kUnreachable;
    m.detail = e.what();
    return m;
  }
  ScanRunner runner(model, c, ref, pre);
  const ScanResult r = runner.run(arm);
  m.duration_s = r.duration_s;
  log::debug("touch: peak force ", r.peak_move_force_N, " N in the move to the touch (free space), ", r.peak_force_N,
               " N in all");
  if (!r.completed) {
    bool no_contact = false, force = false;
    for (const auto& e : r.events) {
      no_contact |= e.kind == SafetyEventKind::kNoContact;
      force |= e.kind == SafetyEventKind::kForceStop;
    }
    m.status = no_contact ? StiffnessStatus::kNoContact
               : force    ? StiffnessStatus::kForceLimit
                          : StiffnessStatus::kSafetyStop;
    m.detail = r.stop_reason;
    return m;
  }
  // Fit F = k d + c over the ramp of the follow phase: d = indentation along -z (m), F the
  // sensed force along -z (on the tissue).
  const auto& pose = *r.session.probe_pose;
  const auto& wrench = *r.session.wrench;
  const auto& phase = r.session.commands->channels.at("phase");
  const double follow_start = r.phase_start_s[static_cast<int>(ScanPhase::kFollow)];
  double sd = 0, sf = 0, sdd = 0, sff = 0, sdf = 0;
  int n = 0;
  double d_min = 1e9, d_max = -1e9;
  for (std::size_t i = 0; i < pose.size(); ++i) {
    if (static_cast<int>(phase(static_cast<Eigen::Index>(i), 0)) != static_cast<int>(ScanPhase::kFollow)) continue;
    if (pose.t[i] < follow_start + o.hold_s) continue;
    const double d = -(pose.position[i] - point).dot(z);
    const double f = -wrench.force[i].dot(z);
    sd += d, sf += f, sdd += d * d, sff += f * f, sdf += d * f;
    d_min = std::min(d_min, d);
    d_max = std::max(d_max, d);
    ++n;
  }
  m.samples = n;
  m.displacement_m = n ? d_max - d_min : 0.0;
  const double var_d = n ? sdd - sd * sd / n : 0.0, var_f = n ? sff - sf * sf / n : 0.0, cov = n ? sdf - sd * sf / n : 0.0;
  if (n < 10 || var_d <= 0.0 || var_f <= 0.0 || m.displacement_m < o.min_displacement_m) {
    m.status = StiffnessStatus::kNonMonotonic;
    m.detail = "the force ramp did not move the probe (" + std::to_string(1e3 * m.displacement_m) + " mm)";
    return m;
  }
  m.stiffness_N_per_m = cov / var_d;
  m.r2 = cov * cov / (var_d * var_f);
  if (m.stiffness_N_per_m <= 0.0 || m.r2 < o.min_r2) {
    m.status = StiffnessStatus::kNonMonotonic;
    m.detail = "force against displacement is not a rising line (k " + std::to_string(m.stiffness_N_per_m) +
               " N/m, R^2 " + std::to_string(m.r2) + ")";
  }
  return m;
}

}  // namespace robus::scan
