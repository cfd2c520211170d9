#pragma once
// Rib boundary delineation by touch: the paper's Algorithm 2 ("Refining Vision-based
// Ultrasound Paths with Touch") and a bisecting variant that reaches a finer boundary with
// fewer touches. Both walk the lateral paths of a sagittal sweep head to toe, touching the skin
// with a stiffness probe, and return every measurement with its class and the medial
// rib-adjacent points of each row: the rib cage boundary.
//
// The listing leaves some things open; the choices made (docs/rib-delineation.md):
//  - k_rib is the running mean of all rib centre points, sternum first (the listing's
//    "(k_prev + k) / i" is meant as that average).
//  - A point is rib when k >= ratio * k_rib, on the centre line and to the sides alike (the
//    listing's side test "k < k_soft" would call half of all soft points rib by noise alone;
//    k_soft is kept and reported as the soft reference).
//  - As in the listing, the side searches start on the row after the first soft row, both
//    underneath its centre (b_l = b_r = c_{i-1}: reported as the boundary's start point), and
//    each later row starts underneath the previous boundary point of its side. If that point is
//    already rib (a boundary that turns inward), the search steps toward the centre until soft.
//  - The boundary point is the last soft point before the first rib point (the "medial
//    rib-adjacent point"; the listing's index arithmetic would give the rib point itself).
//  - A side ends at the lateral border (the end of the lateral path, or where the skin turns
//    steeper than max_tilt_deg): when the search passes it without finding rib, that side is
//    done for every later row.
//  - A failed measurement (no contact, force limit, non-monotonic response, unreachable) ends
//    that row's search on that side: the row is skipped there, said so, and the next row
//    starts from the last good boundary. Failed centre points skip their row.
#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ribs/lateral_paths.h"
#include "ribs/stiffness_measurement.h"

namespace robus::ribs {

enum class Strategy { kPaper, kBisect };
const char* to_string(Strategy s);

struct RibDelineationOptions {
  Strategy strategy = Strategy::kPaper;
  double ratio = 0.8;            // eta: rib when k >= ratio * k_rib (the paper's 0.8)
  double step_m = 0.01;          // paper: spacing of the touches along a lateral path (10 mm)
  double resolution_m = 0.0025;  // bisect: width of the final soft/rib bracket
  // bisect: first step of the bracketing search from the predicted boundary (doubling after;
  // without a prediction the search gallops out from the centre).
  double bracket_step_m = 0.005;
  double trend_damping = 1.0;    // bisect: share of the last row-to-row boundary step predicted
  int max_probes = 500;          // a hard stop against a runaway search
  // The lateral border: a path's usable part ends where the skin turns more than this from the
  // anterior axis (+y) toward the flank. Touches on the steep flanks slide, and there the rib
  // cage is out of the sweeps' reach anyway.
  double max_tilt_deg = 50.0;
};

// One touch: where, along which normal and with the array (or tip) along which axis.
using StiffnessProber = std::function<StiffnessMeasurement(const Eigen::Vector3d& point,
                                                                 const Eigen::Vector3d& normal,
                                                                 const Eigen::Vector3d& array_axis)>;
// The skin normal (outward, unit) at a point of a lateral path.
using NormalAt = std::function<Eigen::Vector3d(const Eigen::Vector3d& point)>;

enum class PointClass { kRib, kSoft, kFailed };
const char* to_string(PointClass c);

struct ProbeRecord {
  int index = 0;
  int row = 0;
  int leg = 0;
  Side side = Side::kCentre;
  double offset_m = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();
  StiffnessMeasurement measurement;
  PointClass cls = PointClass::kFailed;
};

struct RowSide {
  enum class Status { kNotSearched, kBoundary, kBorder, kFailed };
  Status status = Status::kNotSearched;
  Eigen::Vector3d boundary = Eigen::Vector3d::Zero();
  double boundary_offset_m = 0.0;
  double soft_offset_m = 0.0, rib_offset_m = 0.0;  // the final bracket (kBoundary)
  int probes = 0;
  std::string note;  // why a side failed or ended
};
const char* to_string(RowSide::Status s);

struct RowResult {
  int row = 0, leg = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::optional<PointClass> centre_class;  // empty: not measured
  RowSide left, right;
};

struct RibDelineation {
  Strategy strategy = Strategy::kPaper;
  std::vector<ProbeRecord> measurements;
  std::vector<RowResult> rows;
  std::vector<Eigen::Vector3d> left, right;  // boundary points, head to toe
  std::optional<Eigen::Vector3d> start;      // centre of the first soft row
  std::optional<double> k_rib, k_soft;
  int probe_count = 0, failed_count = 0;
  double probing_time_s = 0.0;               // arm time of all touches
  std::vector<std::string> notes;            // skipped rows, borders, ... in order
  bool complete = false;                     // a soft row was found and the search ran to its end
};

// Throws InputError for invalid options. Never throws for failed touches (they are recorded).
RibDelineation delineate_ribs(const std::vector<LateralPath>& rows, const NormalAt& normal_at,
                              const StiffnessProber& probe, const RibDelineationOptions& options);

}  // namespace robus::ribs
