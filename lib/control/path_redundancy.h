#pragma once
// Redundancy resolution along a path of task poses, before the arm moves.
//
// A 7-joint arm reaches a 6-D pose on a one-parameter family of configurations (its
// self-motion). Chaining inverse-kinematics solutions greedily, each seeded by the last, follows
// whatever part of that family the first solution happened to be on; on long sweeps whose probe
// tilts across the flank that chain can run into a joint limit where another part of the family
// would have passed with room to spare, and a restart then jumps branch (a reconfiguration the
// torque controller cannot make while it holds the probe on the skin).
//
// This solver keeps many candidate configurations per pose instead: continuations of the
// previous pose's candidates, neighbours moved both ways along the self-motion (the null vector
// of the Jacobian) by as much as the link allows, and fresh solutions from spread-out seeds.
// Consecutive candidates are linked only when no joint moves faster than `link_rate_rad_per_s`
// (the rate at which the controller's posture task can follow, so the chain is one the arm can
// actually track), and dynamic programming picks the chain of least joint travel plus a penalty
// for coming near a joint limit. Pruning keeps candidates spread along the self-motion, so a
// chain that has to move over to another part of it long before a limit is still there. Where
// no linked chain exists the path jumps (counted in the result) and the caller decides whether
// that is acceptable.
#include <vector>

#include <Eigen/Geometry>

#include "control/inverse_kinematics.h"
#include "control/robot_model.h"

namespace robus::control {

struct PathRedundancyOptions {
  InverseKinematicsOptions ik;          // tolerances and the joint margin every candidate keeps
  int max_candidates = 48;              // candidates kept per pose
  int per_bin = 2;                      // at most this many per 0.1 rad of the first joint (spread)
  double bin_rad = 0.1;
  int fresh_seeds = 6;                  // random-seed solutions added ...
  int fresh_every = 10;                 // ... at every this-many-th pose (and the first, and where few survive)
  double distinct_rad = 0.02;           // candidates closer than this (every joint) are one
  double max_step_rad = 0.35;           // largest joint change between linked consecutive poses
  double link_rate_rad_per_s = 0.1;     // fastest change along the self-motion between them ...
  double link_floor_rad = 0.05;         // ... but always at least this much
  double comfortable_margin_rad = 0.4;  // closer than this to a limit is penalised ...
  double margin_weight = 2.0;           // ... by weight * (1 - margin / comfortable)^2 per joint and pose
  double preferred_weight = 0.02;       // cost per rad from `preferred`, per pose
  double jump_cost = 1000.0;            // cost of an unlinked step (a branch change)
  unsigned seed = 17;                   // of the random seeds (results are reproducible)
};

struct PathRedundancyResult {
  std::vector<Vector7d> q;           // one per target; empty if some target is unreachable
  bool reachable = false;
  std::size_t unreachable_index = 0;  // first target no candidate reached (when !reachable)
  InverseKinematicsResult best_failure;  // closest attempt at that target
  int jumps = 0;                     // unlinked steps in the chosen chain
  std::size_t first_jump_index = 0;  // target index after the first jump
  double min_joint_margin_rad = 0.0;
  double max_step_rad = 0.0;         // largest joint change between consecutive chosen q
  double worst_position_error_m = 0.0;
  double worst_orientation_error_rad = 0.0;
};

// `targets` are task-frame poses in the base frame, in path order, reached at `times` (s,
// non-decreasing; the links' rate limit uses them). `q_hint` (the arm's current configuration)
// and `preferred` (a comfortable posture, e.g. the middle of the joint ranges) seed the first
// pose's candidates.
PathRedundancyResult resolve_path_redundancy(const RobotModel& model, const std::vector<Eigen::Isometry3d>& targets,
                                             const std::vector<double>& times, const Vector7d& q_hint,
                                             const Vector7d& preferred,
                                             const PathRedundancyOptions& options = {});

// Smallest distance of q to a (non-continuous) joint limit.
double joint_limit_margin(const RobotModel& model, const Vector7d& q);

}  // namespace robus::control
