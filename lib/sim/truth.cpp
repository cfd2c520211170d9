#include "sim/truth.h"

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

}  // namespace robus::sim
