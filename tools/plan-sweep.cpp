// plan-sweep: ultrasound sweep paths on a surface mesh — geodesics by edge flips (FlipOut) and
// the paper's serpentine sweeps (Algorithm 1) with transducer frames and timing, and the rib-aware
// under-rib and soft-tissue sweeps planned from a rib boundary (RIBS.json).
#include <chrono>

#include <opencv2/imgcodecs.hpp>

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "io/json_util.h"
#include "mesh/geodesic.h"
#include "mesh/surface_query.h"
#include "plan/mesh_input.h"
#include "plan/path_preview.h"
#include "plan/rib_sweeps.h"
#include "plan/serpentine.h"

using namespace robus;

namespace {

void write_preview(const std::string& file, const cv::Mat& pic, bool force) {
  AtomicOutput out(file, force);
  if (!cv::imwrite(out.temp_path(), pic)) throw RuntimeFailure(file + ": cannot write PNG");
  out.commit();
}

}  // namespace

int main(int argc, char** argv) {
  Command cmd("plan-sweep",
              "Ultrasound sweep paths on a surface mesh: geodesics (FlipOut), serpentine sweeps and the rib-aware "
              "under-rib and soft-tissue sweeps.");
  auto& cli = cmd.cli();
  cli.require_subcommand(1);
  cli.fallthrough();
  cmd.add_output("Output JSON (- for stdout)", false, "-");
  std::string mesh_path, ribs_path, preview;
  std::vector<double> region;
  plan::PathOptions po;
  po.normal_smoothing_m = 0.015;

  auto* geo = cli.add_subcommand("geodesic", "Geodesic between two vertices (JSON: length_m and the path points)");
  int from = -1, to = -1;
  geo->add_option("MESH", mesh_path, "Surface mesh (.ply)")->required();
  geo->add_option("--from", from, "Start vertex (index in file order)")->required();
  geo->add_option("--to", to, "End vertex")->required();

  // Options every sweep has: timing, force, waypoints, normals, region, preview.
  auto add_path_options = [&](CLI::App* sub) {
    sub->add_option("--speed", po.speed_m_per_s, "Transducer speed (m/s)")->capture_default_str()->check(CLI::Range(1e-4, 1.0));
    // --force is every tool's overwrite flag, so the desired force has its own name.
    sub->add_option("--contact-force", po.force_N, "Desired contact force (N), applied along -n")->capture_default_str()->check(CLI::Range(0.0, 50.0));
    sub->add_option("--spacing", po.spacing_m, "Waypoint spacing along the path (m)")->capture_default_str()
        ->check(CLI::Range(1e-4, 0.05));
    sub->add_option("--preview", preview, "PNG picture of the mesh with the path");
    sub->add_option("--normal-smoothing", po.normal_smoothing_m,
                    "Smooth the normals along the path (Gaussian, m of arc length; 0 = the interpolated normal "
                    "at each point)")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 0.2));
    sub->add_option("--region", region,
                    "Plan only on the mesh inside this box X0,Y0,Z0,X1,Y1,Z1 (m, mesh frame), e.g. to keep the "
                    "sweeps off the edges of the scanned region")
        ->delimiter(',');
  };
  // Options of the serpentine (Algorithm 1), shared by the soft-tissue sweep.
  double width = 0.045, slab = 0.0;
  std::string bands = "ambient";
  std::vector<double> u_long, u_lat;
  auto add_serpentine_options = [&](CLI::App* sub) {
    sub->add_option("--width", width, "Sweep width w (m), the transducer face length")->capture_default_str()
        ->check(CLI::Range(0.001, 1.0));
    sub->add_option("--u-long", u_long, "Override the longitudinal axis X,Y,Z (phantom frame)")->delimiter(',');
    sub->add_option("--u-lat", u_lat, "Override the lateral axis X,Y,Z")->delimiter(',');
    sub->add_option("--bands", bands,
                    "ambient: bands are slabs of the longitudinal coordinate (the paper); surface: bands w wide "
                    "along the skin (better coverage on steep flanks)")
        ->capture_default_str()->check(CLI::IsMember({"ambient", "surface"}));
    sub->add_option("--centre-slab", slab,
                    "Take each band's lateral extremes within this fraction of w around the band centre "
                    "(0 = anywhere in the band, the paper's listing to the letter)")
        ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  };

  auto* serp = cli.add_subcommand("serpentine", "Serpentine sweep (Algorithm 1) with frames and timing -> PATH.json");
  std::string axis = "sagittal";
  serp->add_option("MESH", mesh_path, "Surface mesh (.ply)")->required();
  serp->add_option("--axis", axis, "sagittal (bands head to toe, legs right to left) or transverse")
      ->capture_default_str()->check(CLI::IsMember({"sagittal", "transverse"}));
  add_serpentine_options(serp);
  add_path_options(serp);

  auto* under = cli.add_subcommand(
      "under-rib",
      "Under-rib sweep: geodesics through the rib boundary points of RIBS.json (left reversed, start, right), "
      "the probe tilted to look under the costal margin -> PATH.json");
  double tilt_deg = -30.0;
  under->add_option("MESH", mesh_path, "Surface mesh (.ply)")->required();
  under->add_option("RIBS", ribs_path, "Rib boundary (RIBS.json from probe-ribs)")->required();
  under->add_option("--tilt-deg", tilt_deg,
                    "Rotation of the surface normal about t (deg). With the binormal toward the bottom-most lateral "
                    "centre point (the feet), negative tilts aim the beam toward the head, under the costal margin; "
                    "0 = perpendicular to the skin")
      ->capture_default_str()->check(CLI::Range(-60.0, 60.0));
  double offset = 0.0;
  under->add_option("--offset", offset,
                    "Beyond the paper: move the boundary points this far caudally (m, perpendicular to the boundary "
                    "seen from above) before the geodesics are drawn")
      ->capture_default_str()->check(CLI::Range(0.0, 0.1));
  add_path_options(under);

  auto* soft = cli.add_subcommand(
      "soft-tissue",
      "Soft-tissue sweep: the transverse serpentine without its portions above the rib boundary of RIBS.json, "
      "reconnected outside the rib region -> PATH.json");
  plan::SoftTissueOptions so;
  soft->add_option("MESH", mesh_path, "Surface mesh (.ply)")->required();
  soft->add_option("RIBS", ribs_path, "Rib boundary (RIBS.json from probe-ribs)")->required();
  add_serpentine_options(soft);
  add_path_options(soft);
  soft->add_option("--face-half-length", so.face_half_length_m,
                   "Half length of the probe face along t (m): the whole face must stay caudal of the boundary "
                   "(0 = the face centre only, the paper's literal cut)")
      ->capture_default_str()->check(CLI::Range(0.0, 0.1));
  soft->add_option("--clearance", so.clearance_m, "Extra distance the face keeps from the boundary (m)")
      ->capture_default_str()->check(CLI::Range(0.0, 0.1));
  soft->add_option("--min-piece", so.min_piece_m, "Drop remaining pieces of a leg shorter than this (m)")
      ->capture_default_str()->check(CLI::Range(0.0, 0.5));
  double fan_deg = 0.0, fan_speed_deg = 10.0;
  soft->add_option("--fan-deg", fan_deg,
                   "Beyond the paper: where a leg ends at the rib boundary, stop and rock the probe about its array "
                   "axis until the beam is this far from the skin normal toward the head, and back (deg; the "
                   "under-rib sweep's 30 meets its sheet). Images the wedge under the margin that neither sweep "
                   "reaches. 0 = no fans, the paper's sweep")
      ->capture_default_str()->check(CLI::Range(0.0, 60.0));
  soft->add_option("--fan-speed", fan_speed_deg, "Angular speed of the fans (deg/s)")
      ->capture_default_str()->check(CLI::Range(1.0, 60.0));

  return cmd.main(argc, argv, [&] {
    check_output_writable(cmd.output(), cmd.force());
    if (!preview.empty()) {
      if (file_extension(preview) != "png") throw UsageError(preview + ": the preview must be a .png file");
      check_output_writable(preview, cmd.force());
    }
    const auto t0 = std::chrono::steady_clock::now();
    std::optional<Eigen::AlignedBox3d> box;
    if (!region.empty()) {
      if (region.size() != 6) throw UsageError("--region needs X0,Y0,Z0,X1,Y1,Z1");
      const Eigen::Vector3d lo(region[0], region[1], region[2]), hi(region[3], region[4], region[5]);
      if ((hi - lo).minCoeff() <= 0.0) throw UsageError("--region: the first corner must be below the second on every axis");
      box = Eigen::AlignedBox3d(lo, hi);
    }
    // The rib boundary is checked before the (slower) mesh is read.
    std::optional<plan::RibBoundary> ribs;
    if (!ribs_path.empty()) ribs = plan::read_rib_boundary(ribs_path);
    const plan::PlanningMesh pm = plan::read_planning_mesh(mesh_path, box);
    const int nv = static_cast<int>(pm.mesh.vertices.size());
    const mesh::MeshSurface surface(pm.mesh.vertices, pm.mesh.triangles, pm.mesh.normals);
    auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
    nlohmann::json inputs = {{"mesh", mesh_path},
                             {"mesh_vertices", nv},
                             {"speed_m_per_s", po.speed_m_per_s},
                             {"force_N", po.force_N},
                             {"spacing_m", po.spacing_m},
                             {"normal_smoothing_m", po.normal_smoothing_m},
                             {"region", region.empty() ? nlohmann::json() : nlohmann::json(region)}};
    auto serpentine_axes = [&](const std::string& which) {
      auto axes = which == "sagittal" ? plan::sagittal_axes(width) : plan::transverse_axes(width);
      axes.centre_slab_fraction = slab;
      for (auto* v : {&u_long, &u_lat}) {
        if (v->empty()) continue;
        if (v->size() != 3 || !(Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]).norm() > 0))
          throw UsageError("--u-long/--u-lat need a non-zero X,Y,Z");
      }
      if (!u_long.empty()) axes.u_long = Eigen::Vector3d(u_long[0], u_long[1], u_long[2]).normalized();
      if (!u_lat.empty()) axes.u_lat = Eigen::Vector3d(u_lat[0], u_lat[1], u_lat[2]).normalized();
      axes.band_metric = bands == "surface" ? plan::SerpentineOptions::BandMetric::kSurface
                                            : plan::SerpentineOptions::BandMetric::kAmbient;
      inputs.update({{"axis", which}, {"width_m", width}, {"centre_slab_fraction", slab}, {"bands", bands},
                     {"u_long", io::json_vector(axes.u_long)}, {"u_lat", io::json_vector(axes.u_lat)}});
      return axes;
    };
    auto finish = [&](nlohmann::json j, const std::vector<plan::Leg>& legs, const plan::TransducerPath& path,
                      const std::string& title, const std::vector<Eigen::Vector3d>& boundary) {
      j["planning_seconds"] = seconds();
      j["provenance"] = provenance().to_json();
      log::info(legs.size(), " legs, ", path.waypoints.size(), " waypoints, ", path.length_m, " m, ", path.duration_s,
                " s at ", po.speed_m_per_s, " m/s; planned in ", seconds(), " s");
      if (!preview.empty())
        write_preview(preview, plan::render_path_preview(surface, legs, path, title, 2000.0, boundary), cmd.force());
      io::write_json_output(cmd.output(), j, "path", cmd.force());
    };
    // A rib sweep that cannot be planned is a problem of the boundary on this mesh: name RIBS.json.
    auto rib_input = [&](auto plan_it) {
      try {
        return plan_it();
      } catch (const std::invalid_argument& e) {
        throw InputError(ribs_path, std::string(e.what()) + " (on the mesh " + mesh_path + ")");
      }
    };
    try {
      if (geo->parsed()) {
        for (int v : {from, to})
          if (v < 0 || v >= nv)
            throw UsageError("vertex " + std::to_string(v) + " is out of range (the mesh has " + std::to_string(nv) + ")");
        const auto g = mesh::geodesic(pm.surface, from, to);
        nlohmann::json j = {{"mesh", mesh_path}, {"from", from}, {"to", to}, {"length_m", g.length_m},
                            {"dijkstra_length_m", g.dijkstra_length_m}, {"flips", g.flips}, {"converged", g.converged},
                            {"points", io::json_vectors(g.points)}, {"provenance", provenance().to_json()}};
        io::write_json_output(cmd.output(), j, "geodesic", cmd.force());
        return;
      }
      if (serp->parsed()) {
        const auto axes = serpentine_axes(axis);
        po.binormal_nominal = axes.u_lat;
        inputs["binormal_nominal"] = io::json_vector(po.binormal_nominal);
        const auto legs = plan::plan_serpentine(pm.surface, axes);
        const auto path = plan::build_path(legs, surface, po);
        finish(plan::path_json(legs, path, inputs), legs, path,
               axis + " serpentine, w = " + std::to_string(width) + " m, " + std::to_string(legs.size()) + " legs", {});
        return;
      }
      if (under->parsed()) {
        if (ribs->lateral_centres.empty())
          throw InputError(ribs_path, "lateral_centres is empty: the under-rib binormal points to the last one");
        plan::UnderRibOptions uo;
        uo.tilt_rad = tilt_deg * M_PI / 180.0;
        uo.offset_m = offset;
        uo.path = po;
        const auto sweep = rib_input([&] { return plan::plan_under_rib(pm.surface, surface, *ribs, uo); });
        inputs.update({{"ribs", ribs_path}, {"tilt_deg", tilt_deg}, {"offset_m", offset},
                       {"binormal_target_m", io::json_vector(sweep.binormal_target)}});
        auto j = plan::path_json(sweep.legs, sweep.path, inputs);
        j["rib_sweep"] = {{"kind", "under-rib"},
                          {"boundary_points_m", io::json_vectors(sweep.chain)},
                          {"boundary_vertices", sweep.vertices},
                          {"max_snap_distance_m", sweep.max_snap_distance_m},
                          {"binormal_target_m", io::json_vector(sweep.binormal_target)},
                          {"tilt_measured_deg", {sweep.tilt_min_deg, sweep.tilt_max_deg}}};
        log::info("under-rib: ", sweep.chain.size(), " boundary points -> ", sweep.vertices.size(),
                  " vertices (snapped within ", 1e3 * sweep.max_snap_distance_m, " mm), tilt ", sweep.tilt_min_deg, "..",
                  sweep.tilt_max_deg, " deg");
        finish(j, sweep.legs, sweep.path,
               "under-rib sweep, tilt " + std::to_string(static_cast<int>(std::lround(tilt_deg))) + " deg, " +
                   std::to_string(sweep.legs.size()) + " geodesics",
               sweep.chain);
        return;
      }
      for (const auto& [side, points, border] : {std::tuple{"left", &ribs->left, &ribs->left_border},
                                                 std::tuple{"right", &ribs->right, &ribs->right_border}})
        if (!points->empty() && !border->has_value())
          log::warn(ribs_path, ": no border row ends the ", side, " search; beyond the last ", side,
                    " boundary point the boundary is extrapolated along its last segment (for a costal arch that "
                    "lies inside the rib region: raise --clearance there)");
      so.serpentine = serpentine_axes("transverse");
      so.path = po;
      so.path.binormal_nominal = -Eigen::Vector3d::UnitZ();  // head to toe, projected
      so.fan.tilt_rad = fan_deg * M_PI / 180.0;
      so.fan.angular_speed_rad_per_s = fan_speed_deg * M_PI / 180.0;
      const auto sweep = rib_input([&] { return plan::plan_soft_tissue(pm.surface, surface, *ribs, so); });
      inputs.update({{"ribs", ribs_path},
                     {"binormal_nominal", io::json_vector(so.path.binormal_nominal)},
                     {"face_half_length_m", so.face_half_length_m},
                     {"clearance_m", so.clearance_m},
                     {"min_piece_m", so.min_piece_m},
                     {"fan_deg", fan_deg},
                     {"fan_speed_deg_per_s", fan_speed_deg}});
      auto j = plan::path_json(sweep.legs, sweep.path, inputs);
      nlohmann::json fans = nlohmann::json::array();
      for (const auto& f : sweep.fans)
        fans.push_back({{"pivot_waypoint", f.pivot},
                        {"leg", f.leg},
                        {"position_m", io::json_vector(sweep.path.waypoints[f.pivot].position)},
                        {"tilt_deg", f.tilt_rad * 180.0 / M_PI},
                        {"face_distance_m", f.face_distance_m},
                        {"duration_s", f.duration_s}});
      const plan::RibRegion region(ribs->region_chain(), plan::lateral_reach(pm.surface));
      const auto& c = sweep.clearance;
      j["rib_sweep"] = {{"kind", "soft-tissue"},
                        {"boundary_m", io::json_vectors(region.extended_chain())},
                        {"full_lateral_legs", sweep.full_lateral_legs},
                        {"kept_pieces", sweep.kept_pieces},
                        {"removed_legs", sweep.removed_legs},
                        {"detours", sweep.detours},
                        {"full_lateral_length_m", sweep.full_lateral_length_m},
                        {"kept_lateral_length_m", sweep.kept_lateral_length_m},
                        {"fans", fans},
                        {"clearance",
                         {{"against", "the boundary of " + ribs_path},
                          {"min_waypoint_m", c.min_centre_m},
                          {"mean_waypoint_m", c.mean_centre_m},
                          {"min_face_m", c.min_face_m},
                          {"waypoints_inside", c.waypoints_inside}}}};
      log::info("soft-tissue: ", sweep.kept_pieces, " pieces of ", sweep.full_lateral_legs, " transverse legs (",
                sweep.removed_legs, " removed, ", sweep.detours, " detours), ", sweep.kept_lateral_length_m, " of ",
                sweep.full_lateral_length_m, " m kept; clearance to the boundary: waypoints >= ", 1e3 * c.min_centre_m,
                " mm, face >= ", 1e3 * c.min_face_m, " mm");
      if (fan_deg > 0.0)
        log::info("soft-tissue: ", sweep.fans.size(), " fans to ", fan_deg, " deg under the margin, ",
                  sweep.fans.empty() ? 0.0 : sweep.fans.size() * sweep.fans.front().duration_s, " s added");
      finish(j, sweep.legs, sweep.path,
             "soft-tissue sweep, w = " + std::to_string(width) + " m, " + std::to_string(sweep.kept_pieces) + " of " +
                 std::to_string(sweep.full_lateral_legs) + " legs kept",
             region.extended_chain());
    } catch (const std::invalid_argument& e) {
      throw InputError(mesh_path, e.what());
    }
  });
}
