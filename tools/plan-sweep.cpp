// plan-sweep: ultrasound sweep paths on a surface mesh — geodesics by edge flips (FlipOut) and
// the paper's serpentine sweeps (Algorithm 1) with transducer frames and timing.
#include <chrono>

#include <opencv2/imgcodecs.hpp>

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "mesh/geodesic.h"
#include "mesh/surface_query.h"
#include "plan/mesh_input.h"
#include "plan/path_preview.h"
#include "plan/serpentine.h"

using namespace robus;

int main(int argc, char** argv) {
  Command cmd("plan-sweep", "Ultrasound sweep paths on a surface mesh: geodesics (FlipOut) and serpentine sweeps.");
  auto& cli = cmd.cli();
  cli.require_subcommand(1);
  cli.fallthrough();
  cmd.add_output("Output JSON (- for stdout)", false, "-");
  std::string mesh_path;

  auto* geo = cli.add_subcommand("geodesic", "Geodesic between two vertices (JSON: length_m and the path points)");
  int from = -1, to = -1;
  geo->add_option("MESH", mesh_path, "Surface mesh (.ply)")->required();
  geo->add_option("--from", from, "Start vertex (index in file order)")->required();
  geo->add_option("--to", to, "End vertex")->required();

  auto* serp = cli.add_subcommand("serpentine", "Serpentine sweep (Algorithm 1) with frames and timing -> PATH.json");
  std::string axis = "sagittal", preview;
  double width = 0.045;
  plan::PathOptions po;
  serp->add_option("MESH", mesh_path, "Surface mesh (.ply)")->required();
  serp->add_option("--axis", axis, "sagittal (bands head to toe, legs right to left) or transverse")
      ->capture_default_str()->check(CLI::IsMember({"sagittal", "transverse"}));
  serp->add_option("--width", width, "Sweep width w (m), the transducer face length")->capture_default_str()
      ->check(CLI::Range(0.001, 1.0));
  serp->add_option("--speed", po.speed_m_per_s, "Transducer speed (m/s)")->capture_default_str()->check(CLI::Range(1e-4, 1.0));
  // --force is every tool's overwrite flag, so the desired force has its own name.
  serp->add_option("--contact-force", po.force_N, "Desired contact force (N), applied along -n")->capture_default_str()->check(CLI::Range(0.0, 50.0));
  serp->add_option("--spacing", po.spacing_m, "Waypoint spacing along the path (m)")->capture_default_str()
      ->check(CLI::Range(1e-4, 0.05));
  serp->add_option("--preview", preview, "PNG picture of the mesh with the path");
  std::vector<double> u_long, u_lat;
  serp->add_option("--u-long", u_long, "Override the longitudinal axis X,Y,Z (phantom frame)")->delimiter(',');
  serp->add_option("--u-lat", u_lat, "Override the lateral axis X,Y,Z")->delimiter(',');
  double slab = 0.0;
  std::string bands = "ambient";
  serp->add_option("--bands", bands,
                   "ambient: bands are slabs of the longitudinal coordinate (the paper); surface: bands w wide "
                   "along the skin (better coverage on steep flanks)")
      ->capture_default_str()->check(CLI::IsMember({"ambient", "surface"}));
  serp->add_option("--centre-slab", slab,
                   "Take each band's lateral extremes within this fraction of w around the band centre "
                   "(0 = anywhere in the band, the paper's listing to the letter)")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));

  po.normal_smoothing_m = 0.015;
  serp->add_option("--normal-smoothing", po.normal_smoothing_m,
                   "Smooth the normals along the path (Gaussian, m of arc length; 0 = the interpolated normal "
                   "at each point)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.2));
  std::vector<double> region;
  serp->add_option("--region", region,
                    "Plan only on the mesh inside this box X0,Y0,Z0,X1,Y1,Z1 (m, mesh frame), e.g. to keep the "
                    "sweeps off the edges of the scanned region")
      ->delimiter(',');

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
    const plan::PlanningMesh pm = plan::read_planning_mesh(mesh_path, box);
    const int nv = static_cast<int>(pm.mesh.vertices.size());
    try {
      if (geo->parsed()) {
        for (int v : {from, to})
          if (v < 0 || v >= nv)
            throw UsageError("vertex " + std::to_string(v) + " is out of range (the mesh has " + std::to_string(nv) + ")");
        const auto g = mesh::geodesic(pm.surface, from, to);
        nlohmann::json pts = nlohmann::json::array();
        for (const auto& p : g.points) pts.push_back({p.x(), p.y(), p.z()});
        nlohmann::json j = {{"mesh", mesh_path}, {"from", from}, {"to", to}, {"length_m", g.length_m},
                            {"dijkstra_length_m", g.dijkstra_length_m}, {"flips", g.flips}, {"converged", g.converged},
                            {"points", pts}, {"provenance", provenance().to_json()}};
        io::write_json_output(cmd.output(), j, "geodesic", cmd.force());
        return;
      }
      auto axes = axis == "sagittal" ? plan::sagittal_axes(width) : plan::transverse_axes(width);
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
      po.binormal_nominal = axes.u_lat;
      const auto legs = plan::plan_serpentine(pm.surface, axes);
      const mesh::MeshSurface surface(pm.mesh.vertices, pm.mesh.triangles, pm.mesh.normals);
      const auto path = plan::build_path(legs, surface, po);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      nlohmann::json inputs = {{"mesh", mesh_path}, {"mesh_vertices", nv}, {"axis", axis}, {"width_m", width},
                               {"speed_m_per_s", po.speed_m_per_s}, {"force_N", po.force_N},
                               {"spacing_m", po.spacing_m}, {"normal_smoothing_m", po.normal_smoothing_m}, {"centre_slab_fraction", slab}, {"bands", bands},
                               {"region", region.empty() ? nlohmann::json() : nlohmann::json(region)},
                               {"u_long", {axes.u_long.x(), axes.u_long.y(), axes.u_long.z()}},
                               {"u_lat", {axes.u_lat.x(), axes.u_lat.y(), axes.u_lat.z()}},
                               {"binormal_nominal", {po.binormal_nominal.x(), po.binormal_nominal.y(), po.binormal_nominal.z()}}};
      auto j = plan::path_json(legs, path, inputs);
      j["planning_seconds"] = seconds;
      j["provenance"] = provenance().to_json();
      log::info(legs.size(), " legs, ", path.waypoints.size(), " waypoints, ", path.length_m, " m, ", path.duration_s,
                " s at ", po.speed_m_per_s, " m/s; planned in ", seconds, " s");
      if (!preview.empty()) {
        const cv::Mat pic = plan::render_path_preview(surface, legs, path,
                                                      axis + " serpentine, w = " + std::to_string(width) + " m, " +
                                                          std::to_string(legs.size()) + " legs");
        AtomicOutput out(preview, cmd.force());
        if (!cv::imwrite(out.temp_path(), pic)) throw RuntimeFailure(preview + ": cannot write PNG");
        out.commit();
      }
      io::write_json_output(cmd.output(), j, "path", cmd.force());
    } catch (const std::invalid_argument& e) {
      throw InputError(mesh_path, e.what());
    }
  });
}
