#pragma once
// Serpentine sweeps over a surface mesh (the paper's Algorithm 1) and the transducer path
// built from them: frames along the path and a time parameterisation.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mesh/geodesic.h"
#include "mesh/surface_query.h"

namespace robus::plan {

struct SerpentineOptions {
  double width_m = 0.045;                          // sweep width w (the transducer face length)
  Eigen::Vector3d u_long = Eigen::Vector3d::UnitZ();   // longitudinal axis (sagittal: head-to-toe)
  Eigen::Vector3d u_lat = -Eigen::Vector3d::UnitX();   // lateral axis (sagittal: right-to-left)
  // Where in the band R the lateral extremes are taken. 0 (default) = anywhere in R, the
  // paper's listing to the letter. On a body whose width changes along u_long that puts the
  // extreme at one edge of each band, so consecutive legs can bunch up in pairs; a positive
  // fraction takes them among the vertices of R within +-fraction*w/2 of the band's centre
  // line instead, so legs are w apart (coverage of both: tests/test_plan_serpentine.cpp).
  double centre_slab_fraction = 0.0;
  // How bands are measured along u_long. kAmbient (default) is the paper's listing: slabs of
  // the coordinate v . u_long. On steep parts (the flanks, for a transverse sweep) a slab of
  // width w holds much more than w of skin, so neighbouring legs leave gaps. kSurface
  // (beyond the paper) measures the distance along the surface from the start side (graph
  // distance over mesh edges from the outermost vertex of every 5 mm lateral bin), so bands
  // are w wide on the skin itself.
  enum class BandMetric { kAmbient, kSurface };
  BandMetric band_metric = BandMetric::kAmbient;
  mesh::GeodesicOptions geodesic;
};

// The paper's two sweeps, in the phantom RAS frame (+x right, +y anterior, +z head).
SerpentineOptions sagittal_axes(double width_m);    // u_long = +z (bands head to toe), u_lat = -x (legs right to left)
SerpentineOptions transverse_axes(double width_m);  // u_long = +x (bands right to left), u_lat = -z (legs head to toe)

struct Leg {
  enum class Kind { kLateral, kConnecting };
  Kind kind;
  int from_vertex, to_vertex;
  mesh::GeodesicPath path;
};

// Algorithm 1: bands of width w along u_long from the maximum down, lateral legs between the
// band's extreme vertices along the alternating lateral direction, connecting legs between
// consecutive lateral legs, every leg a geodesic (one shared FlipOut network).
// Throws std::invalid_argument for a width that gives no band.
std::vector<Leg> plan_serpentine(const mesh::SurfaceMesh& mesh, const SerpentineOptions& options);

struct Waypoint {
  double t_s;
  Eigen::Vector3d position;     // m, on the surface
  Eigen::Quaterniond orientation;  // probe frame: x = t, y = b, z = n (toward the tail)
  double force_N;               // desired contact force magnitude, applied along -n
  int leg;
};

struct PathOptions {
  double speed_m_per_s = 0.01;
  double force_N = 15.0;
  double spacing_m = 0.002;  // waypoint spacing along the path
  // The binormal b is this direction projected onto the plane perpendicular to n (the face's
  // short axis); t = b x n.
  Eigen::Vector3d binormal_nominal = -Eigen::Vector3d::UnitX();
  // Gaussian smoothing of the normals along the path (standard deviation in m of arc length;
  // 0 = the interpolated normal at each point, the paper's definition). The probe face rests
  // on a patch centimetres wide, so the normal it feels is an average; smoothing also keeps
  // the mesh's small-scale bumps out of the orientation the arm must follow.
  double normal_smoothing_m = 0.0;
};

struct TransducerPath {
  std::vector<Waypoint> waypoints;
  std::vector<std::pair<std::size_t, std::size_t>> leg_waypoints;  // [first, last] per leg
  double length_m = 0.0;
  double duration_s = 0.0;
};

// Frames and timing along the legs: waypoints every `spacing_m` of arc length, normal from the
// barycentric interpolation of the vertex normals at the closest surface point, binormal from
// the nominal direction projected, t = b x n, time = arc length / speed.
TransducerPath build_path(const std::vector<Leg>& legs, const mesh::MeshSurface& surface,
                          const PathOptions& options);

// Area fraction of the faces at least `border_margin_m` from the mesh boundary that the
// transducer footprint (length `width_m` along t, sliding along the path) covers.
double footprint_coverage(const mesh::MeshSurface& surface, const TransducerPath& path, double width_m,
                          double border_margin_m);

// PATH.json (schema: schemas/path.schema.json).
nlohmann::json path_json(const std::vector<Leg>& legs, const TransducerPath& path, const nlohmann::json& inputs);

}  // namespace robus::plan
