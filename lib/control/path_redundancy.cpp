#include "control/path_redundancy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include <Eigen/SVD>

namespace robus::control {

double joint_limit_margin(const RobotModel& model, const Vector7d& q) {
  double m = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kDof; ++i) {
    const auto& l = model.joint_limits()[i];
    if (l.continuous) continue;
    m = std::min({m, q[i] - l.lower, l.upper - q[i]});
  }
  return m;
}

namespace {

struct Node {
  Vector7d q;
  Vector7d self_motion = Vector7d::Zero();  // unit null vector of J at q (the arm has one redundant DOF)
  double cost = 0.0;
  int parent = -1;
  bool jumped = false;
};

double limit_penalty(const RobotModel& model, const Vector7d& q, const PathRedundancyOptions& o) {
  double penalty = 0.0;
  for (int i = 0; i < kDof; ++i) {
    const auto& l = model.joint_limits()[i];
    if (l.continuous) continue;
    const double m = std::min(q[i] - l.lower, l.upper - q[i]);
    if (m < o.comfortable_margin_rad) {
      const double s = 1.0 - std::max(0.0, m) / o.comfortable_margin_rad;
      penalty += o.margin_weight * s * s;
    }
  }
  return penalty;
}

double max_abs_difference(const Vector7d& a, const Vector7d& b) { return (a - b).cwiseAbs().maxCoeff(); }

}  // namespace

PathRedundancyResult resolve_path_redundancy(const RobotModel& model, const std::vector<Eigen::Isometry3d>& targets,
                                             const std::vector<double>& times, const Vector7d& q_hint,
                                             const Vector7d& preferred, const PathRedundancyOptions& o) {
  PathRedundancyResult r;
  if (targets.empty()) {
    r.reachable = true;
    return r;
  }
  if (times.size() != targets.size()) throw std::invalid_argument("resolve_path_redundancy: one time per target");
  RobotData data = model.make_data();
  std::mt19937_64 rng(o.seed);
  auto random_configuration = [&]() {
    Vector7d q;
    for (int i = 0; i < kDof; ++i) {
      const auto& l = model.joint_limits()[i];
      const double lo = l.continuous ? -M_PI : l.lower, hi = l.continuous ? M_PI : l.upper;
      q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
    }
    return q;
  };

  std::vector<std::vector<Node>> layers(targets.size());
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const Eigen::Isometry3d& target = targets[i];
    const std::vector<Node>* previous = i > 0 ? &layers[i - 1] : nullptr;
    const double allowed = previous ? std::max(o.link_floor_rad, o.link_rate_rad_per_s * (times[i] - times[i - 1])) : 0.0;
    std::vector<Vector7d> found;
    InverseKinematicsResult best_failure;
    best_failure.position_error_m = std::numeric_limits<double>::infinity();
    // Solve from a seed, pulled toward `pull` in the null space; keep it if it is new.
    auto attempt = [&](const Vector7d& seed, const Vector7d& pull) {
      const InverseKinematicsResult s = solve_inverse_kinematics(model, data, target, seed, pull, o.ik);
      if (!s.converged) {
        if (s.position_error_m + s.orientation_error_rad <
            best_failure.position_error_m + best_failure.orientation_error_rad)
          best_failure = s;
        return;
      }
      for (const Vector7d& f : found)
        if (max_abs_difference(f, s.q) < o.distinct_rad) return;
      found.push_back(s.q);
    };
    auto add_fresh = [&](int count) {
      for (int k = 0; k < count; ++k) {
        const Vector7d seed = random_configuration();
        attempt(seed, seed);
      }
    };

    if (!previous) {
      attempt(q_hint, preferred);
      attempt(q_hint, q_hint);
      // The probe's roll is what a new plane usually needs: the arm's own configuration with
      // the last joint turned.
      for (const double turn : {M_PI / 2, -M_PI / 2, M_PI, -M_PI}) {
        Vector7d seed = q_hint;
        seed[kDof - 1] += turn;
        seed = clamp_to_limits(model, seed, o.ik.joint_margin_rad);
        attempt(seed, preferred);
      }
      attempt(preferred, preferred);
      add_fresh(4 * o.fresh_seeds);
    } else {
      // Each candidate continues, and also moves both ways along its self-motion by what a link
      // allows, so the candidates spread along the self-motion as the path goes on.
      for (const Node& p : *previous) {
        attempt(p.q, p.q);
        // Scaled so that the fastest joint moves `allowed`.
        const Vector7d self_motion = p.self_motion / std::max(1e-9, p.self_motion.cwiseAbs().maxCoeff());
        for (const double sign : {-1.0, 1.0}) {
          const Vector7d seed = clamp_to_limits(model, p.q + sign * 0.8 * allowed * self_motion, o.ik.joint_margin_rad);
          attempt(seed, seed);
        }
      }
      if (i % static_cast<std::size_t>(std::max(1, o.fresh_every)) == 0 || previous->size() < 3 || found.size() < 3)
        add_fresh(o.fresh_seeds);
    }
    if (found.empty()) add_fresh(4 * o.fresh_seeds);
    if (found.empty()) {
      r.unreachable_index = i;
      r.best_failure = best_failure;
      return r;
    }

    std::vector<Node> nodes;
    nodes.reserve(found.size());
    for (const Vector7d& q : found) {
      Node n;
      n.q = q;
      update_kinematics(model, data, q);
      n.self_motion = Eigen::JacobiSVD<Matrix6x7d>(data.J, Eigen::ComputeFullV).matrixV().col(kDof - 1);
      // A weak pull toward the preferred posture keeps the arm well-conditioned where the
      // limits do not decide; the first pose also pays the way from the arm's configuration.
      const double penalty = limit_penalty(model, q, o) + o.preferred_weight * (q - preferred).norm();
      if (!previous) {
        n.cost = penalty + (q - q_hint).norm();
      } else {
        double best_linked = std::numeric_limits<double>::infinity(), best_jump = best_linked;
        int linked = -1, jump = -1;
        for (std::size_t j = 0; j < previous->size(); ++j) {
          const Node& p = (*previous)[j];
          const Vector7d dq = q - p.q;
          const double c = p.cost + dq.norm();
          // The part of the step that moves the probe is the task's; only the rest, along the
          // self-motion, has to be made by the posture task and is rate-limited.
          const double self = (p.self_motion * p.self_motion.dot(dq)).cwiseAbs().maxCoeff();
          if (dq.cwiseAbs().maxCoeff() <= o.max_step_rad && self <= allowed) {
            if (c < best_linked) best_linked = c, linked = static_cast<int>(j);
          } else if (c < best_jump) {
            best_jump = c, jump = static_cast<int>(j);
          }
        }
        if (linked >= 0) {
          n.cost = best_linked + penalty;
          n.parent = linked;
        } else {
          n.cost = best_jump + o.jump_cost + penalty;
          n.parent = jump;
          n.jumped = true;
        }
      }
      nodes.push_back(n);
    }
    std::sort(nodes.begin(), nodes.end(), [](const Node& a, const Node& b) { return a.cost < b.cost; });
    // Keep the cheapest, but spread: at most per_bin per bin of the first joint, which moves
    // most along the self-motion of an arm whose first and third axes are parallel at rest.
    std::vector<Node>& kept = layers[i];
    std::vector<std::pair<long, int>> bins;
    for (const Node& n : nodes) {
      if (static_cast<int>(kept.size()) >= o.max_candidates) break;
      bool distinct = true;
      for (const Node& k : kept)
        if (max_abs_difference(k.q, n.q) < o.distinct_rad) distinct = false;
      if (!distinct) continue;
      const long bin = std::lround(n.q[0] / o.bin_rad);
      auto it = std::find_if(bins.begin(), bins.end(), [&](const auto& b) { return b.first == bin; });
      if (it == bins.end()) {
        bins.emplace_back(bin, 0);
        it = bins.end() - 1;
      }
      if (it->second >= o.per_bin) continue;
      ++it->second;
      kept.push_back(n);
    }
  }

  // Back-track the cheapest chain.
  r.q.resize(targets.size());
  int index = 0;  // layers are sorted by cost
  for (std::size_t i = targets.size(); i-- > 0;) {
    const Node& n = layers[i][static_cast<std::size_t>(index)];
    r.q[i] = n.q;
    if (n.jumped) {
      ++r.jumps;
      r.first_jump_index = i;  // ends as the earliest
    }
    index = n.parent;
  }
  r.reachable = true;
  r.min_joint_margin_rad = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < targets.size(); ++i) {
    r.min_joint_margin_rad = std::min(r.min_joint_margin_rad, joint_limit_margin(model, r.q[i]));
    if (i > 0) r.max_step_rad = std::max(r.max_step_rad, max_abs_difference(r.q[i], r.q[i - 1]));
    update_kinematics(model, data, r.q[i]);
    r.worst_position_error_m = std::max(r.worst_position_error_m, (targets[i].translation() - data.position).norm());
    r.worst_orientation_error_rad =
        std::max(r.worst_orientation_error_rad, Eigen::AngleAxisd(data.rotation * targets[i].linear().transpose()).angle());
  }
  return r;
}

}  // namespace robus::control
