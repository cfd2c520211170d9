#include "sim/truth.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>

#include "io/json_util.h"

namespace robus::sim {

double polyline_length(const std::vector<Eigen::Vector3d>& pts) {
  double len = 0.0;
  for (std::size_t i = 1; i < pts.size(); ++i) len += (pts[i] - pts[i - 1]).norm();
  return len;
}

nlohmann::json phantom_truth(const Phantom& ph, const TruthOptions& o) {
  const auto& po = ph.options();
  nlohmann::json j;
  const Eigen::Vector3d lo = ph.box_min(), hi = ph.box_max();
  j["frame"] = {
      {"name", "phantom RAS"},
      {"units", "m"},
      {"origin", "centre of the phantom's footprint on the table top"},
      {"axes", {{"x", "toward the patient's right"}, {"y", "anterior: up, away from the table"},
                {"z", "superior: toward the head"}}},
      {"left_means", "the patient's left (-x)"},
      {"table_top_y_m", 0.0},
      {"extent_m", {{"x", {lo.x(), hi.x()}}, {"y", {0.0, hi.y()}}, {"z", {lo.z(), hi.z()}}}}};
  const SkinMesh mesh = ph.skin_mesh();
  j["skin"] = {{"area_m2", mesh.area()},
               {"apex_height_m", ph.skin_height(0.0, 0.0)},
               {"half_length_m", po.half_length},
               {"half_width_right_m", po.half_width_right},
               {"half_width_left_m", po.half_width_left}};
  const auto left = ph.rib_boundary(false, o.boundary_step_m);
  const auto right = ph.rib_boundary(true, o.boundary_step_m);
  j["rib_boundary"] = {{"left", io::json_vectors(left)},
                       {"right", io::json_vectors(right)},
                       {"length_m", {{"left", polyline_length(left)}, {"right", polyline_length(right)},
                                     {"total", polyline_length(left) + polyline_length(right)}}},
                       {"xiphoid_m", io::json_vector(ph.skin_point(0.0, ph.rib_margin_z(0.0)))},
                       {"definition", "costal margin z = b(x); the rib region is z > b(x)"}};
  j["ribs"] = {{"skin_to_bone_m", po.skin_to_bone}, {"radius_m", po.rib_radius}, {"pitch_m", po.rib_pitch}};

  nlohmann::json lesions = nlohmann::json::array();
  for (const auto& l : ph.lesions())
    lesions.push_back({{"name", l.name}, {"kind", l.kind}, {"organ", l.organ}, {"center_m", io::json_vector(l.center)},
                       {"diameter_m", l.diameter}, {"volume_m3", l.volume()}, {"volume_cm3", l.volume() * 1e6},
                       {"depth_below_skin_m", ph.depth_below_skin(l.center)}});
  j["lesions"] = lesions;
  nlohmann::json organs = nlohmann::json::array();
  for (const auto& e : ph.organs())
    organs.push_back({{"name", e.name}, {"tissue", tissue_name(e.tissue)}, {"center_m", io::json_vector(e.center)},
                      {"semi_axes_m", io::json_vector(e.semi_axes)}, {"yaw_rad", e.yaw}, {"volume_m3", e.volume()}});
  j["organs"] = organs;
  nlohmann::json vessels = nlohmann::json::array();
  for (const auto& v : ph.vessels())
    vessels.push_back({{"name", v.name}, {"tissue", tissue_name(v.tissue)}, {"x_m", v.x}, {"y_m", v.y},
                       {"radius_m", v.radius}, {"z_range_m", {v.z0, v.z1}}});
  j["vessels"] = vessels;

  nlohmann::json xs = nlohmann::json::array(), zs = nlohmann::json::array(), k = nlohmann::json::array();
  for (double x = -po.half_width_left; x <= po.half_width_right + 1e-9; x += o.grid_step_m) xs.push_back(x);
  for (double z = -po.half_length; z <= po.half_length + 1e-9; z += o.grid_step_m) zs.push_back(z);
  for (const auto& z : zs) {
    nlohmann::json row = nlohmann::json::array();
    for (const auto& x : xs) {
      const double xx = x.get<double>(), zz = z.get<double>();
      if (ph.in_footprint(xx, zz))
        row.push_back(ph.contact_stiffness(xx, zz));
      else
        row.push_back(nullptr);
    }
    k.push_back(row);
  }
  j["stiffness"] = {{"soft_nominal_N_per_m", po.k_soft}, {"rib_N_per_m", po.k_rib},
                    {"paper_ratio_threshold", 0.8},
                    {"grid", {{"x_m", xs}, {"z_m", zs}, {"k_N_per_m", k},
                              {"layout", "k_N_per_m[i][j] at (x_m[j], z_m[i]); null outside the footprint"}}}};
  return j;
}

namespace {

// The point of triangle (a, b, c) closest to p: the region of p among the vertices, edges and
// face, from the barycentric signs of its projection.
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + ab * (d1 / (d1 - d3));
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double den = 1.0 / (va + vb + vc);
  return a + ab * (vb * den) + ac * (vc * den);
}

}  // namespace

MeshSkinError mesh_skin_error(const Phantom& phantom, const std::vector<Eigen::Vector3d>& vertices, double end_margin_m,
                              double min_height_m) {
  const SkinMesh skin = phantom.skin_mesh();
  // Triangles binned in 1 cm cells by their bounding boxes.
  constexpr double kCell = 0.01;
  const auto key = [](long i, long j, long k) {
    return (static_cast<std::uint64_t>(i + (1 << 20)) << 42) | (static_cast<std::uint64_t>(j + (1 << 20)) << 21) |
           static_cast<std::uint64_t>(k + (1 << 20));
  };
  const auto cell = [](double v) { return static_cast<long>(std::floor(v / kCell)); };
  std::unordered_map<std::uint64_t, std::vector<int>> grid;
  for (int t = 0; t < static_cast<int>(skin.triangles.size()); ++t) {
    const auto& tri = skin.triangles[static_cast<std::size_t>(t)];
    Eigen::Vector3d lo = skin.vertices[tri[0]], hi = lo;
    for (int k = 1; k < 3; ++k) {
      lo = lo.cwiseMin(skin.vertices[tri[k]]);
      hi = hi.cwiseMax(skin.vertices[tri[k]]);
    }
    for (long i = cell(lo.x()); i <= cell(hi.x()); ++i)
      for (long j = cell(lo.y()); j <= cell(hi.y()); ++j)
        for (long k = cell(lo.z()); k <= cell(hi.z()); ++k) grid[key(i, j, k)].push_back(t);
  }
  MeshSkinError e;
  e.vertices = vertices.size();
  std::vector<double> abs_d;
  double sum_signed = 0.0;
  const double z_max = phantom.options().half_length - end_margin_m;
  for (const auto& p : vertices) {
    if (std::abs(p.z()) > z_max || p.y() < min_height_m) continue;
    double best = std::numeric_limits<double>::infinity(), sign = 1.0;
    // Grow the searched cube until the nearest triangle found lies inside it.
    for (double r = kCell; r <= 0.16; r *= 2.0) {
      for (long i = cell(p.x() - r); i <= cell(p.x() + r); ++i)
        for (long j = cell(p.y() - r); j <= cell(p.y() + r); ++j)
          for (long k = cell(p.z() - r); k <= cell(p.z() + r); ++k) {
            const auto it = grid.find(key(i, j, k));
            if (it == grid.end()) continue;
            for (int t : it->second) {
              const auto& tri = skin.triangles[static_cast<std::size_t>(t)];
              const Eigen::Vector3d q =
                  closest_on_triangle(p, skin.vertices[tri[0]], skin.vertices[tri[1]], skin.vertices[tri[2]]);
              const double d = (p - q).norm();
              if (d < best) {
                best = d;
                const Eigen::Vector3d n = skin.normals[tri[0]] + skin.normals[tri[1]] + skin.normals[tri[2]];
                sign = n.dot(p - q) >= 0.0 ? 1.0 : -1.0;
              }
            }
          }
      if (best <= r) break;
    }
    if (!std::isfinite(best)) continue;
    abs_d.push_back(best);
    sum_signed += sign * best;
  }
  e.supported = abs_d.size();
  if (abs_d.empty()) return e;
  std::sort(abs_d.begin(), abs_d.end());
  double sum = 0.0;
  for (double d : abs_d) sum += d;
  e.mean_abs_m = sum / abs_d.size();
  e.mean_signed_m = sum_signed / abs_d.size();
  e.median_abs_m = abs_d[abs_d.size() / 2];
  e.p95_abs_m = abs_d[static_cast<std::size_t>(0.95 * (abs_d.size() - 1))];
  e.max_abs_m = abs_d.back();
  return e;
}

}  // namespace robus::sim
