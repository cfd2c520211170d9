#include "report/mesh_view.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace robus::report {

namespace {

io::TriangleMesh cluster(const io::TriangleMesh& in, double cell, const Eigen::Vector3d& origin) {
  std::unordered_map<long long, int> cell_index;
  std::vector<int> remap(in.vertices.size());
  io::TriangleMesh out;
  std::vector<int> counts;
  for (std::size_t i = 0; i < in.vertices.size(); ++i) {
    const Eigen::Vector3d c = ((in.vertices[i] - origin) / cell).array().floor();
    const long long key = (static_cast<long long>(c.x()) * 2097152LL + static_cast<long long>(c.y())) * 2097152LL +
                          static_cast<long long>(c.z());
    auto [it, added] = cell_index.emplace(key, static_cast<int>(out.vertices.size()));
    if (added) {
      out.vertices.push_back(Eigen::Vector3d::Zero());
      counts.push_back(0);
    }
    out.vertices[static_cast<std::size_t>(it->second)] += in.vertices[i];
    ++counts[static_cast<std::size_t>(it->second)];
    remap[i] = it->second;
  }
  for (std::size_t i = 0; i < out.vertices.size(); ++i) out.vertices[i] /= counts[i];
  for (const auto& t : in.triangles) {
    const Eigen::Vector3i r(remap[static_cast<std::size_t>(t[0])], remap[static_cast<std::size_t>(t[1])],
                            remap[static_cast<std::size_t>(t[2])]);
    if (r[0] == r[1] || r[1] == r[2] || r[0] == r[2]) continue;
    out.triangles.push_back(r);
  }
  return out;
}

double round1(double x) { return std::round(x * 10.0) / 10.0; }

}  // namespace

DecimatedMesh decimate_mesh(const io::TriangleMesh& mesh, std::size_t max_triangles) {
  DecimatedMesh d;
  d.source_triangles = mesh.triangles.size();
  if (mesh.triangles.size() <= max_triangles || mesh.vertices.empty()) {
    d.mesh = mesh;
    return d;
  }
  Eigen::Vector3d lo = mesh.vertices[0], hi = mesh.vertices[0];
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const double diag = std::max((hi - lo).norm(), 1e-9);
  // From a fine cell, grow until it fits (clustering 100k vertices takes milliseconds).
  double cell = diag / 1000.0;
  for (int iter = 0; iter < 80; ++iter) {
    d.mesh = cluster(mesh, cell, lo);
    d.cell_m = cell;
    if (d.mesh.triangles.size() <= max_triangles) break;
    cell *= 1.15;
  }
  return d;
}

nlohmann::json view_json(const io::TriangleMesh& mesh, const std::vector<ViewPolyline>& lines) {
  nlohmann::json v = nlohmann::json::array(), f = nlohmann::json::array(), ls = nlohmann::json::array();
  for (const auto& p : mesh.vertices)
    for (int k = 0; k < 3; ++k) v.push_back(round1(1000.0 * p[k]));
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) f.push_back(t[k]);
  for (const auto& l : lines) {
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& p : l.points)
      for (int k = 0; k < 3; ++k) pts.push_back(round1(1000.0 * p[k]));
    ls.push_back({{"label", l.label}, {"color", l.color}, {"dots", l.dots}, {"p", pts}});
  }
  return {{"v", v}, {"f", f}, {"lines", ls}};
}

std::vector<Eigen::Vector3d> path_points(const nlohmann::json& path, std::size_t max_points) {
  std::vector<Eigen::Vector3d> pts;
  const auto w = path.find("waypoints");
  if (w == path.end() || !w->is_array() || w->empty()) return pts;
  const std::size_t n = w->size();
  const std::size_t step = std::max<std::size_t>(1, (n + max_points - 1) / std::max<std::size_t>(1, max_points));
  for (std::size_t i = 0; i < n; i += step) {
    const auto& p = (*w)[i]["position_m"];
    pts.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  }
  if ((n - 1) % step != 0) {
    const auto& p = w->back()["position_m"];
    pts.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  }
  return pts;
}

}  // namespace robus::report
