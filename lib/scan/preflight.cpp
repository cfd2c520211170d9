#include "scan/preflight.h"

#include <cmath>
#include <cstdio>

#include "control/path_redundancy.h"
#include "core/errors.h"

namespace robus::scan {

namespace {
std::string describe(const Eigen::Vector3d& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.3f, %.3f, %.3f) m", p.x(), p.y(), p.z());
  return buf;
}
}  // namespace

PreflightResult preflight(const control::RobotModel& model, const ReferenceTrajectory& ref, const ScanConfig& config,
                          const control::Vector7d& q_now, const PreflightOptions& o) {
  if (ref.samples.size() < 2) throw InputError(ref.input, "the reference has fewer than 2 poses");
  const auto& s = config.safety;
  PreflightResult r;

  // The poses to check, in the order the arm visits them: the clearance pose above pose 0 (the
  // end of the joint-space move), the stand-off above pose 0, the path's poses every
  // sample_spacing_m of travel or sample_interval_s, and the retraction above the last pose.
  struct Checked {
    std::string what;
    Eigen::Vector3d position;
    Eigen::Quaterniond orientation;
    double t = 0.0;
  };
  std::vector<Checked> checks;
  const ReferenceSample& first = ref.samples.front();
  const Eigen::Vector3d up_first = first.orientation * Eigen::Vector3d::UnitZ();
  // The body's top from the poses in contact (a replay's lifts do not count).
  double top = -1e9;
  for (const auto& p : ref.samples)
    if (p.contact) top = std::max(top, p.position.y());
  if (top < -1e8) top = first.position.y();
  const Eigen::Vector3d standoff = first.position + (first.contact ? config.contact.standoff_m : 0.0) * up_first;
  r.clearance_y_m = std::max(standoff.y(), top + config.contact.clearance_m);
  // Times of the free-space poses (for the redundancy resolution's rate limit): as if the arm
  // moved there at the approach speed, which is slower than the runner does.
  const double v = std::max(1e-3, config.contact.approach_speed_m_per_s);
  const double t_standoff = first.t - (standoff - first.position).norm() / v;
  const Eigen::Vector3d clearance(standoff.x(), r.clearance_y_m, standoff.z());
  checks.push_back({"the clearance pose above pose 0", clearance, first.orientation,
                    t_standoff - (clearance - standoff).norm() / v});
  checks.push_back({"the stand-off above pose 0", standoff, first.orientation, t_standoff});
  std::size_t last_checked = 0;
  for (std::size_t i = 0; i < ref.samples.size(); ++i) {
    const ReferenceSample& p = ref.samples[i];
    const ReferenceSample& l = ref.samples[last_checked];
    const bool due = i == 0 || i + 1 == ref.samples.size() || (p.position - l.position).norm() >= o.sample_spacing_m ||
                     p.t - l.t >= o.sample_interval_s;
    if (!due) continue;
    checks.push_back({"pose " + std::to_string(i), p.position, p.orientation, p.t});
    last_checked = i;
  }
  const ReferenceSample& last = ref.samples.back();
  checks.push_back({"the retraction above the last pose",
                    last.position + config.contact.retract_m * (last.orientation * Eigen::Vector3d::UnitZ()),
                    last.orientation, last.t + config.contact.retract_m / v});

  std::vector<Eigen::Isometry3d> targets;
  std::vector<double> times;
  targets.reserve(checks.size());
  for (const Checked& c : checks) {
    for (int i = 0; i < 3; ++i)
      if (c.position[i] < s.workspace_min_m[i] || c.position[i] > s.workspace_max_m[i])
        throw InputError(ref.input, c.what + " at " + describe(c.position) +
                                        " (phantom frame) is outside the workspace box");
    Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
    target.translation() = c.position;
    target.linear() = c.orientation.toRotationMatrix();
    targets.push_back(config.base_from_phantom * target);
    times.push_back(c.t);
  }

  // The inverse kinematics prefers the middle of the joint ranges for the first pose; along the
  // path the redundancy resolution keeps the chain on one branch and away from the limits.
  control::Vector7d middle = q_now;
  for (int i = 0; i < control::kDof; ++i) {
    const auto& l = model.joint_limits()[i];
    if (!l.continuous) middle[i] = 0.5 * (l.lower + l.upper);
  }
  control::PathRedundancyOptions ro = o.redundancy;
  ro.ik.joint_margin_rad = s.planning_joint_margin_rad;
  ro.ik.position_tolerance_m = 0.2 * o.position_tolerance_m;
  ro.ik.orientation_tolerance_rad = 0.2 * o.orientation_tolerance_rad;
  // Links no faster than the runner's posture generator moves the null-space target.
  ro.link_rate_rad_per_s = s.posture_speed_rad_per_s;
  const control::PathRedundancyResult chain = control::resolve_path_redundancy(model, targets, times, q_now, middle, ro);
  if (!chain.reachable) {
    const Checked& c = checks[chain.unreachable_index];
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  " is unreachable with the joints %.2f rad inside their limits: best pose is %.1f mm and %.1f deg off",
                  s.planning_joint_margin_rad, 1e3 * chain.best_failure.position_error_m,
                  chain.best_failure.orientation_error_rad * 180.0 / M_PI);
    throw InputError(ref.input, c.what + " at " + describe(c.position) + buf);
  }
  r.clearance_q = chain.q[0];
  r.start_q = chain.q[1];
  for (std::size_t i = 2; i + 1 < checks.size(); ++i) r.postures.push_back({checks[i].t, chain.q[i]});
  r.poses_checked = static_cast<int>(checks.size());
  r.worst_position_error_m = chain.worst_position_error_m;
  r.worst_orientation_error_rad = chain.worst_orientation_error_rad;
  r.min_joint_margin_rad = chain.min_joint_margin_rad;
  r.branch_changes = chain.jumps;
  if (chain.jumps > 0) {
    r.first_branch_change = checks[chain.first_jump_index].what;
    r.first_branch_change_t = checks[chain.first_jump_index].t;
  }
  for (std::size_t i = 1; i < r.postures.size(); ++i) {
    const double step = (r.postures[i].q - r.postures[i - 1].q).cwiseAbs().maxCoeff();
    if (step > r.max_posture_step_rad) {
      r.max_posture_step_rad = step;
      r.max_posture_step_t = r.postures[i].t;
    }
  }
  return r;
}

control::Vector7d posture_at(const std::vector<PostureSample>& p, double t, std::size_t& cursor) {
  if (p.empty()) return control::Vector7d::Zero();
  if (t <= p.front().t) return p.front().q;
  if (t >= p.back().t) return p.back().q;
  if (cursor + 1 >= p.size() || p[cursor].t > t) cursor = 0;
  while (cursor + 1 < p.size() && p[cursor + 1].t <= t) ++cursor;
  const double s = (t - p[cursor].t) / (p[cursor + 1].t - p[cursor].t);
  return p[cursor].q + s * (p[cursor + 1].q - p[cursor].q);
}

}  // namespace robus::scan
