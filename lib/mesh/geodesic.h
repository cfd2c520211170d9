// Geodesic paths on triangle meshes by intrinsic edge flips ("FlipOut", after Sharp & Crane
// 2020, "You can find geodesic paths in triangle meshes by just flipping edges").
//
// A path between two mesh vertices starts as the shortest path along mesh edges (A* with the
// Euclidean distance as heuristic, which is exact Dijkstra because the heuristic is consistent).
// It is then shortened on an intrinsic triangulation of the surface: the path is a chain of
// intrinsic edges, and at every path vertex where the path turns by a wedge angle < pi on one
// side, the intrinsic edges inside that wedge are flipped away (FlipOut) so the path slides over
// the surface. It stops when every interior path vertex has angles >= pi - angle_eps on both
// sides (a boundary vertex: on its interior side), i.e. the path is locally shortest, a
// geodesic. This is a *locally* shortest path in the homotopy class of the start path; on most
// meshes and for endpoints not too far apart it is also the globally shortest.
//
// The intrinsic triangulation keeps "signposts" (the direction of each intrinsic halfedge as an
// angle in the tangent space of its tail vertex, measured in true radians from a reference
// input edge) so each intrinsic edge can be traced as a straight line over the unfolded input
// triangles; that gives the 3D polyline of a path on the input surface, with a point wherever
// it crosses an input edge.
//
// The mesh must be a manifold (boundary allowed), consistently oriented triangle mesh without
// degenerate triangles; vertices not referenced by any triangle are allowed but unreachable.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

namespace robus::mesh {

struct SurfaceMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;  // counter-clockwise seen from outside
};

// A point of a path on the input surface: a mesh vertex, or a point on a mesh edge
// position = (1 - t) * vertices[v0] + t * vertices[v1].
struct SurfacePoint {
  enum class Type { Vertex, Edge };
  Type type = Type::Vertex;
  int v0 = -1;
  int v1 = -1;  // == v0 for a vertex
  double t = 0.0;
};

struct GeodesicPath {
  std::vector<Eigen::Vector3d> points;       // 3D polyline on the input surface, from -> to
  std::vector<SurfacePoint> surface_points;  // same size as points
  std::vector<int> segment_faces;            // points.size()-1: an input triangle holding both
                                             // points[i] and points[i+1]
  std::vector<int> path_vertices;            // mesh vertices the geodesic passes through
                                             // (including both ends)
  double length_m = 0.0;           // intrinsic length of the shortened path
  double dijkstra_length_m = 0.0;  // length of the edge path it started from
  int flips = 0;                   // intrinsic edge flips done while shortening this path
  bool converged = false;          // every interior path vertex is straight (>= pi - angle_eps)
};

struct GeodesicOptions {
  // Total number of intrinsic edge flips allowed in one shorten() call (all paths together).
  // When it is reached, shortening stops and unfinished paths report converged = false.
  long max_flips = 10'000'000;
  // Number of FlipOut steps (one per processed path vertex) allowed in one shorten() call.
  long max_iterations = 10'000'000;
  // A path vertex counts as straight when both its angles are >= pi - angle_eps; an edge is
  // only flipped when its far vertex angle is < pi - angle_eps (keeps triangles non-degenerate).
  double angle_eps = 1e-9;
};

namespace detail {
struct Network;  // intrinsic triangulation + paths (geodesic.cpp)
}

// Several paths shortened on one shared intrinsic triangulation. Path edges are never flipped,
// so every path stays valid while the others are shortened. A path whose FlipOut wedge contains
// an edge of another path waits until that path has moved; if it never does, it stays
// unshortened at that vertex and reports converged = false. Paths only meet at vertices, so
// two paths whose geodesics cross (rather than touch at shared end points) block each other at
// the crossing: put crossing paths in separate networks. The legs of a sweep do not cross.
// Not thread-safe for concurrent mutation; path() is const and may run concurrently.
class GeodesicNetwork {
 public:
  // Builds the halfedge connectivity and intrinsic triangulation. Throws std::invalid_argument
  // for an empty mesh, bad vertex indices, degenerate triangles, non-manifold edges or
  // vertices, or inconsistently oriented neighbouring triangles.
  explicit GeodesicNetwork(const SurfaceMesh& mesh);
  ~GeodesicNetwork();
  GeodesicNetwork(GeodesicNetwork&&) noexcept;
  GeodesicNetwork& operator=(GeodesicNetwork&&) noexcept;
  GeodesicNetwork(const GeodesicNetwork&) = delete;
  GeodesicNetwork& operator=(const GeodesicNetwork&) = delete;

  // Adds the shortest edge path from -> to on the current intrinsic triangulation (the input
  // mesh edges as long as nothing was shortened yet). Returns the path id (0, 1, ...).
  // Throws std::invalid_argument for a vertex out of range or not connected to the other.
  int add_path(int from_vertex, int to_vertex);

  // FlipOut on all paths until each is locally shortest (or a cap of `options` is reached).
  void shorten(const GeodesicOptions& options = {});

  int num_paths() const;
  // The current state of path `id` traced onto the input surface. Throws std::out_of_range.
  GeodesicPath path(int id) const;
  // Total intrinsic edge flips done so far.
  long total_flips() const;

 private:
  std::unique_ptr<detail::Network> net_;
};

// One geodesic between two mesh vertices (builds a network with one path).
GeodesicPath geodesic(const SurfaceMesh& mesh, int from_vertex, int to_vertex,
                      const GeodesicOptions& options = {});

}  // namespace robus::mesh
