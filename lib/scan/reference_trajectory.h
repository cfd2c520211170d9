#pragma once
// What the robot is asked to follow, in the phantom frame: a time-parameterised probe pose,
// desired contact force and contact direction. Built from a planned sweep (PATH.json of
// plan-sweep) or from an expert's session (the replay controller of the paper: the recorded
// probe pose, the contact direction from the streaming POD of the recorded force, and the
// expert's force along it).
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "io/session.h"
#include "scan/scan_config.h"

namespace robus::scan {

struct ReferenceSample {
  double t = 0.0;                                                   // s from the start
  Eigen::Vector3d position = Eigen::Vector3d::Zero();               // probe face centre (m)
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // probe frame
  double force_N = 0.0;                                             // desired force along n
  Eigen::Vector3d normal = -Eigen::Vector3d::UnitZ();               // direction of the force on the tissue
  bool contact = true;                                              // the reference is in contact
  int leg = 0;                                                      // leg (path) or move (replay)
};

class ReferenceTrajectory {
 public:
  std::string source;     // "path" or "replay"
  std::string input;      // the file it came from
  std::vector<ReferenceSample> samples;  // t strictly increasing
  int legs = 1;

  double duration() const { return samples.empty() ? 0.0 : samples.back().t; }
  // Interpolated sample at t (clamped to the ends): linear in position and force, slerp in
  // orientation, normal renormalised, contact and leg of the earlier sample. `cursor` keeps
  // the search O(1) for increasing t; no allocation.
  ReferenceSample sample(double t, std::size_t& cursor) const;
};

// A plan-sweep PATH.json. Throws InputError(path, ...) on schema problems, non-finite or
// non-unit values, non-increasing times, or forces above `force_cap_N` are saturated (the
// count is reported in `saturated`).
ReferenceTrajectory read_path_reference(const std::string& path, double force_cap_N, int* saturated = nullptr);

// An expert session (probe_pose and wrench streams in the phantom frame).
ReferenceTrajectory session_reference(const io::Session& session, const std::string& path,
                                      const ReplayOptions& options);

}  // namespace robus::scan
