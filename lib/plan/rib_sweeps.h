#pragma once
// The rib-aware sweeps of the paper's "Refining Vision-based Ultrasound Paths with Touch":
//  - the under-rib sweep: geodesics through the rib boundary points (RIBS.json from probe-ribs),
//    the probe angled to look under the costal margin;
//  - the soft-tissue sweep: the transverse serpentine with its portions above the rib boundary
//    removed, the remaining pieces reconnected by geodesics that stay out of the rib region.
// Orientation rules of "Compliant Frame Parameterization"; the choices (the sign of the tilt, the
// cut, the footprint test) are explained in docs/rib-sweeps.md.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mesh/geodesic.h"
#include "mesh/surface_query.h"
#include "plan/serpentine.h"
#include "plan/subcostal_fan.h"

namespace robus::plan {

// What the sweeps need of RIBS.json (schemas/ribs.schema.json).
struct RibBoundary {
  std::vector<Eigen::Vector3d> left, right;      // medial rib-adjacent points, midline outward
  std::optional<Eigen::Vector3d> start;          // boundary.start_m: the first soft centre point
  std::vector<Eigen::Vector3d> lateral_centres;  // centre of every lateral path, head to toe
  // Where the search of a side ended at the lateral border without finding rib: the outermost soft
  // measurement of the first "border" row after that side's last boundary point. The margin must
  // pass above it, so the rib region's extension beyond the last boundary point goes through it.
  std::optional<Eigen::Vector3d> left_border, right_border;
  // The one continuous chain of the under-rib sweep: left reversed (from the left lateral end to
  // the midline), the start point when there is one (Algorithm 2 connects b_l and b_r to it), then
  // right (midline to the right lateral end).
  std::vector<Eigen::Vector3d> chain() const;
  // The chain of the rib region: chain() with the border points at its ends.
  std::vector<Eigen::Vector3d> region_chain() const;
};

// Validates against the embedded schema "ribs" and checks what the schema cannot: every
// coordinate finite, at least 2 boundary points. Throws InputError(path, ...) (exit 2).
RibBoundary parse_rib_boundary(const nlohmann::json& doc, const std::string& path);
RibBoundary read_rib_boundary(const std::string& path);
// The true boundary of the digital phantom from `phantom-sim truth` (rib_boundary.left/right,
// each from the midline outward), validated against the schema "phantom-truth".
RibBoundary read_truth_rib_boundary(const std::string& path);

// The rib region seen from above (the table plane x, z): the side toward the head (+z) of a
// boundary chain that runs from the patient's left to the right, extended at both ends along its
// end segments to |x| = lateral_reach_m (horizontally when an end segment turns back medially or
// is steeper than 80 degrees), and closed over the head. Works for any chain, also one that is not
// a function of x (even-odd rule).
class RibRegion {
 public:
  RibRegion(std::vector<Eigen::Vector3d> chain, double lateral_reach_m);
  // In the rib region (x, z of p; y ignored).
  bool contains(const Eigen::Vector3d& p) const;
  // Distance from p to the extended chain in the table plane (x, z), i.e. seen from above. On the
  // sloping skin the distance along the skin is larger, so clearances in this measure are conservative.
  double distance(const Eigen::Vector3d& p) const;
  // Negative inside the rib region, positive outside (caudal of the boundary).
  double signed_distance(const Eigen::Vector3d& p) const { return contains(p) ? -distance(p) : distance(p); }
  // The chain with its two extensions (left to right).
  const std::vector<Eigen::Vector3d>& extended_chain() const { return chain_; }

 private:
  std::vector<Eigen::Vector3d> chain_;
  std::vector<Eigen::Vector2d> polygon_;  // (x, z), closed over the head
};

// The transducer frame of the under-rib sweep at a point with (smoothed) surface normal `ns`:
// t from the nominal binormal projected onto the tangent plane (t = b x n), n = ns rotated by
// `tilt_rad` about t, b = the nominal binormal projected onto the plane perpendicular to n,
// t = b x n (the same t: the nominal lies in the plane of ns and b; where it is steeper than the
// tilt, b is the tangent-plane binormal rotated with n, not the flipped projection). Columns t, b, n (the probe frame's x, y, z). With the nominal binormal toward the
// feet, a negative tilt turns n toward b and so the beam (-n) toward -b: toward the head, under
// the costal margin.
Eigen::Matrix3d under_rib_frame(const Eigen::Vector3d& ns, const Eigen::Vector3d& binormal_nominal, double tilt_rad);

struct UnderRibOptions {
  double tilt_rad = -30.0 * M_PI / 180.0;  // rotation of the surface normal about t (the paper: -30 deg)
  // Beyond the paper: move every boundary point this far caudally, perpendicular to the boundary
  // (seen from above, away from the rib region), before snapping (0 = through the points).
  double offset_m = 0.0;
  PathOptions path;                       // speed, force, spacing, normal smoothing (binormal_nominal unused)
  mesh::GeodesicOptions geodesic;
};

struct UnderRibSweep {
  std::vector<Leg> legs;                     // one geodesic per consecutive pair of boundary vertices
  TransducerPath path;
  std::vector<Eigen::Vector3d> chain;        // the boundary points, in sweep order (before the offset)
  std::vector<int> vertices;                 // the mesh vertex each point snapped to (duplicates dropped)
  double max_snap_distance_m = 0.0;          // from a (shifted) point to its vertex
  Eigen::Vector3d binormal_target = Eigen::Vector3d::Zero();  // the bottom-most lateral centre point
  // Measured on the result: angle between each waypoint's n and the (smoothed) surface normal.
  double tilt_min_deg = 0.0, tilt_max_deg = 0.0;
};

// Throws std::invalid_argument when fewer than 2 distinct vertices remain after snapping or the
// boundary has no lateral centre point.
UnderRibSweep plan_under_rib(const mesh::SurfaceMesh& mesh, const mesh::MeshSurface& surface, const RibBoundary& ribs,
                             const UnderRibOptions& options);

// Path options with the nominal binormal from head to toe (-z), the soft-tissue sweep's.
inline PathOptions head_to_toe_path_options() {
  PathOptions p;
  p.binormal_nominal = -Eigen::Vector3d::UnitZ();
  return p;
}

struct SoftTissueOptions {
  SerpentineOptions serpentine = transverse_axes(0.035);  // the full transverse sweep
  PathOptions path = head_to_toe_path_options();          // n = surface normal, b head to toe projected
  // The whole probe face, +-face_half_length_m along t around the waypoint, must lie caudal of the
  // boundary by at least clearance_m (0 half length = the face centre only, the paper's literal cut).
  double face_half_length_m = 0.0225;
  double clearance_m = 0.002;          // absorbs the change of t by the normal smoothing after the cut
  double min_piece_m = 0.01;           // shorter remaining pieces of a leg are dropped
  double sample_spacing_m = 0.002;     // where the legs are tested
  int max_detour_depth = 6;            // reconnections that enter the rib region are split this often
  // Beyond the paper: a fan under the costal margin where a leg ends at the boundary (off while
  // fan.tilt_rad is 0; fan.face_half_length_m is taken from face_half_length_m).
  SubcostalFanOptions fan;
};

struct Clearance {
  double min_centre_m = 0.0, mean_centre_m = 0.0;  // signed distance of the waypoints
  double min_face_m = 0.0;                         // of the probe face (its ends and 3 inner points)
  int waypoints_inside = 0;                        // waypoints in the rib region
};

struct SoftTissueSweep {
  std::vector<Leg> legs;
  TransducerPath path;
  int full_lateral_legs = 0;          // lateral legs of the full transverse sweep
  int kept_pieces = 0;                // remaining lateral pieces
  int removed_legs = 0;               // lateral legs removed completely
  int detours = 0;                    // reconnections split to stay out of the rib region
  double full_lateral_length_m = 0.0, kept_lateral_length_m = 0.0;
  Clearance clearance;                // against the boundary of RIBS.json (not the truth)
  std::vector<SubcostalFan> fans;     // where the path fans under the margin (SoftTissueOptions::fan)
};

// Throws std::invalid_argument when nothing of the sweep remains or a reconnection cannot be
// kept out of the rib region.
SoftTissueSweep plan_soft_tissue(const mesh::SurfaceMesh& mesh, const mesh::MeshSurface& surface,
                                 const RibBoundary& ribs, const SoftTissueOptions& options);

// The smallest signed distance to `region` of the probe face at waypoint `w`: its ends
// (+-face_half_length_m along t), its centre and the points halfway.
double face_signed_distance(const Waypoint& w, const RibRegion& region, double face_half_length_m);

// Signed distances of a path's waypoints and probe faces (+-face_half_length_m along t) to a
// rib region, e.g. the phantom's true one.
Clearance path_clearance(const TransducerPath& path, const RibRegion& region, double face_half_length_m);

// Distance (3D) from p to a polyline (a single point counts as one).
double polyline_distance(const std::vector<Eigen::Vector3d>& polyline, const Eigen::Vector3d& p);

// The lateral reach used for a mesh's rib region: the largest |x| of its vertices + 5 cm.
double lateral_reach(const mesh::SurfaceMesh& mesh);

}  // namespace robus::plan
