#include "scan/preflight.h"

#include <cmath>
#include <cstdio>
#include <random>
#include <cstdlib>

#include "control/inverse_kinematics.h"
#include "core/errors.h"

namespace robus::scan {

namespace {
std::string describe(const Eigen::Vector3d& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.3f, %.3f, %.3f) m", p.x(), p.y(), p.z());
  return buf;
}

double joint_margin(const control::RobotModel& model, const control::Vector7d& q) {
  double m = 1e9;
  for (int i = 0; i < control::kDof; ++i) {
    const auto& l = model.jointLimits()[i];
    if (l.continuous) continue;
    m = std::min({m, q[i] - l.lower, l.upper - q[i]});
  }
  return m;
}
}  // namespace

PreflightResult preflight(const control::RobotModel& model, const ReferenceTrajectory& ref, const ScanConfig& config,
                          const control::Vector7d& q_now, const PreflightOptions& o) {
  if (ref.samples.size() < 2) throw InputError(ref.input, "the reference has fewer than 2 poses");
  const auto& s = config.safety;
  PreflightResult r;
  r.min_joint_margin_rad = 1e9;
  control::RobotData data = model.makeData();
  control::InverseKinematicsOptions ik;
  ik.joint_margin_rad = s.planning_joint_margin_rad;
  ik.position_tolerance_m = 0.2 * o.position_tolerance_m;
  ik.orientation_tolerance_rad = 0.2 * o.orientation_tolerance_rad;

  // The inverse kinematics pulls toward the middle of the joint ranges (limit avoidance), so
  // the chain of solutions along the path stays away from the limits and from branch switches.
  control::Vector7d middle = q_now;
  for (int i = 0; i < control::kDof; ++i) {
    const auto& l = model.jointLimits()[i];
    if (!l.continuous) middle[i] = 0.5 * (l.lower + l.upper);
  }
  auto check = [&](const Eigen::Vector3d& p_ph, const Eigen::Quaterniond& q_ph, const std::string& what,
                   control::Vector7d& seed) {
    for (int i = 0; i < 3; ++i)
      if (p_ph[i] < s.workspace_min_m[i] || p_ph[i] > s.workspace_max_m[i])
        throw InputError(ref.input, what + " at " + describe(p_ph) + " (phantom frame) is outside the workspace box");
    Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
    target.translation() = p_ph;
    target.linear() = q_ph.toRotationMatrix();
    target = config.base_from_phantom * target;
    auto sol = control::solve_inverse_kinematics(model, data, target, seed, middle, ik);
    if (!sol.converged) {
      // The chain from the previous pose can run into a joint limit where another branch of the
      // arm's redundancy still reaches the pose: retry from the arm's own configuration and
      // from a fixed set of spread-out seeds, keeping the solution nearest the previous one.
      std::mt19937_64 rng(17);
      control::InverseKinematicsResult best;
      double best_distance = 1e18;
      for (int k = 0; k < 5 + o.restarts; ++k) {
        control::Vector7d start = q_now;
        // First the arm's own configuration with the wrist turned (the probe's roll is what a
        // new plane usually needs), then spread-out random seeds.
        static const double kWristTurns[] = {0.0, M_PI / 2, -M_PI / 2, M_PI, -M_PI};
        if (k < 5) {
          start[control::kDof - 1] += kWristTurns[k];
          start = control::clamp_to_limits(model, start, s.planning_joint_margin_rad);
        } else
          for (int i = 0; i < control::kDof; ++i) {
            const auto& l = model.jointLimits()[i];
            const double lo = l.continuous ? -M_PI : l.lower, hi = l.continuous ? M_PI : l.upper;
            start[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
          }
        auto again = control::solve_inverse_kinematics(model, data, target, start, middle, ik);
        if (!again.converged) {
          if (!best.converged && again.position_error_m + again.orientation_error_rad <
                                     sol.position_error_m + sol.orientation_error_rad)
            sol = again;
          continue;
        }
        const double distance = (again.q - seed).norm();
        if (distance < best_distance) {
          best = again;
          best_distance = distance;
        }
      }
      if (best.converged) sol = best;
    }
    if (sol.position_error_m > o.position_tolerance_m || sol.orientation_error_rad > o.orientation_tolerance_rad) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    " is unreachable with the joints %.2f rad inside their limits: best pose is %.1f mm and %.1f deg off",
                    s.planning_joint_margin_rad, 1e3 * sol.position_error_m, sol.orientation_error_rad * 180.0 / M_PI);
      throw InputError(ref.input, what + " at " + describe(p_ph) + buf);
    }
    r.worst_position_error_m = std::max(r.worst_position_error_m, sol.position_error_m);
    r.worst_orientation_error_rad = std::max(r.worst_orientation_error_rad, sol.orientation_error_rad);
    r.min_joint_margin_rad = std::min(r.min_joint_margin_rad, joint_margin(model, sol.q));
    ++r.poses_checked;
    seed = sol.q;
    return sol.q;
  };

  control::Vector7d seed = q_now;
  const ReferenceSample& first = ref.samples.front();
  const Eigen::Vector3d up_first = first.orientation * Eigen::Vector3d::UnitZ();
  // The body's top from the poses in contact (a replay's lifts do not count).
  double top = -1e9;
  for (const auto& p : ref.samples)
    if (p.contact) top = std::max(top, p.position.y());
  if (top < -1e8) top = first.position.y();
  const Eigen::Vector3d standoff = first.position + (first.contact ? config.contact.standoff_m : 0.0) * up_first;
  r.clearance_y_m = std::max(standoff.y(), top + config.contact.clearance_m);
  r.start_q = check(standoff, first.orientation, "the stand-off above pose 0", seed);
  control::Vector7d clearance_seed = r.start_q;
  r.clearance_q = check(Eigen::Vector3d(standoff.x(), r.clearance_y_m, standoff.z()), first.orientation,
                        "the clearance pose above pose 0", clearance_seed);
  std::size_t last_checked = 0;
  for (std::size_t i = 0; i < ref.samples.size(); ++i) {
    const ReferenceSample& p = ref.samples[i];
    const ReferenceSample& l = ref.samples[last_checked];
    const bool due = i == 0 || i + 1 == ref.samples.size() || (p.position - l.position).norm() >= o.sample_spacing_m ||
                     p.t - l.t >= o.sample_interval_s;
    if (!due) continue;
    r.postures.push_back({p.t, check(p.position, p.orientation, "pose " + std::to_string(i), seed)});
    last_checked = i;
  }
  for (std::size_t i = 1; i < r.postures.size(); ++i) {
    const double step = (r.postures[i].q - r.postures[i - 1].q).cwiseAbs().maxCoeff();
    if (step > r.max_posture_step_rad) {
      r.max_posture_step_rad = step;
      r.max_posture_step_t = r.postures[i].t;
    }
  }
  const ReferenceSample& last = ref.samples.back();
  control::Vector7d end_seed = seed;
  check(last.position + config.contact.retract_m * (last.orientation * Eigen::Vector3d::UnitZ()), last.orientation,
        "the retraction above the last pose", end_seed);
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
