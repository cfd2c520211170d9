#pragma once
// The data of the page's 3D view: the patient mesh decimated by vertex clustering and the planned
// sweeps as polylines, in millimetres, as compact JSON for the viewer script.
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "io/mesh_io.h"

namespace robus::report {

// Vertex-cluster decimation: vertices are merged per cubic cell (at their mean), triangles that
// collapse are dropped; the cell grows until at most `max_triangles` remain.
struct DecimatedMesh {
  io::TriangleMesh mesh;
  double cell_m = 0.0;  // 0: the mesh as it was (small enough)
  std::size_t source_triangles = 0;
};
DecimatedMesh decimate_mesh(const io::TriangleMesh& mesh, std::size_t max_triangles);

struct ViewPolyline {
  std::string label;
  std::string color;
  std::vector<Eigen::Vector3d> points;  // m
  bool dots = false;  // draw as points (e.g. the rib boundary points)
};

// {"v": [x,y,z,... mm rounded to 0.1], "f": [i,j,k,...], "lines": [{label, color, dots, p: [...]}]}
nlohmann::json view_json(const io::TriangleMesh& mesh, const std::vector<ViewPolyline>& lines);

// The waypoints of a path JSON (schemas/path.schema.json), at most max_points of them (evenly).
std::vector<Eigen::Vector3d> path_points(const nlohmann::json& path, std::size_t max_points);

}  // namespace robus::report
