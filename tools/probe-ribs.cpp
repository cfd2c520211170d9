// probe-ribs: delineate the rib cage by touch. Walks the lateral paths of a sagittal sweep
// with a stiffness probe on the arm (the paper's Algorithm 2, or a bisecting search) and writes
// every measurement, its rib/soft class and the rib boundary points (RIBS.json).
#include <cstdio>

#include <opencv2/imgcodecs.hpp>

#include "bench/open_arm.h"
#include "bench/simulated_bench.h"
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "mesh/surface_query.h"
#include "plan/mesh_input.h"
#include "ribs/lateral_paths.h"
#include "ribs/rib_delineation.h"
#include "ribs/ribs_output.h"
#include "scan/robot_loader.h"
#include "scan/stiffness_probe.h"

int main(int argc, char** argv) {
  using namespace robus;
  Command cmd("probe-ribs",
              "Delineate the rib cage by touch along the lateral paths of a sagittal sweep (the paper's "
              "Algorithm 2, or a bisecting search) -> RIBS.json.");
  std::string mesh_path, path_file, robot_file, tip_link, config_file, map_file, strategy = "paper";
  ribs::RibDelineationOptions ro;
  scan::StiffnessProbeOptions po;
  double tip_m = 0.010, clearance_m = 0.08;
  long seed = -1;
  auto& cli = cmd.cli();
  cli.add_option("MESH", mesh_path, "Surface mesh (.ply) the sweep was planned on (skin normals)")->required();
  cli.add_option("SAGITTAL_PATH", path_file, "Sagittal serpentine from plan-sweep (PATH.json)")->required();
  cmd.add_output("RIBS.json (- for stdout)", false, "-");
  cli.add_option("--strategy", strategy,
                 "paper: Algorithm 2, fixed steps; bisect: bracket each row's boundary and bisect it")
      ->capture_default_str()->check(CLI::IsMember({"paper", "bisect"}));
  cli.add_option("--ratio", ro.ratio, "Soft-tissue-to-rib stiffness ratio eta: rib when k >= eta * k_rib")
      ->capture_default_str()->check(CLI::Range(0.01, 1.0));
  cli.add_option("--step", ro.step_m, "Spacing of the touches along a lateral path (m, paper strategy)")
      ->capture_default_str()->check(CLI::Range(0.001, 0.1));
  cli.add_option("--resolution", ro.resolution_m, "Final bracket of the boundary (m, bisect strategy)")
      ->capture_default_str()->check(CLI::Range(0.0005, 0.05));
  cli.add_option("--trend", ro.trend_damping,
                 "bisect: share of the last row-to-row boundary step the prediction of the next row takes")
      ->capture_default_str()->check(CLI::Range(0.0, 2.0));
  cli.add_option("--max-probes", ro.max_probes, "Stop after this many touches")->capture_default_str()
      ->check(CLI::Range(1, 10000));
  cli.add_option("--max-tilt", ro.max_tilt_deg,
                 "Lateral border: stop where the skin turns more than this from anterior (degrees)")
      ->capture_default_str()->check(CLI::Range(1.0, 90.0));
  cli.add_option("--map", map_file, "PNG picture of the stiffness values and the boundary on the mesh");
  bench::ArmSpec arm_spec;
  bench::add_arm_options(cmd, arm_spec);
  cli.add_option("--robot", robot_file, "URDF of the arm (default: the built-in Franka Panda)");
  cli.add_option("--tip-link", tip_link,
                 "The URDF link the probe is mounted on (overrides tip_link of --config; default: the tree's single leaf)");
  cli.add_option("--config", config_file, "Scan configuration JSON (schemas/scan-config.schema.json)");
  CLI::Option* tip_option = cli.add_option("--tip", tip_m,
                 "Side of the touch probe's flat square tip on the simulated arm (m); 0 touches with the "
                 "ultrasound transducer's face instead")
      ->capture_default_str()->check(CLI::Range(0.0, 0.05));
  cli.add_option("--clearance", clearance_m, "Lift between touches (m above the point)")->capture_default_str()
      ->check(CLI::Range(0.005, 0.2));
  cli.add_option("--force-start", po.force_start_N, "Force ramp of a touch: from (N)")->capture_default_str()
      ->check(CLI::Range(0.5, 30.0));
  cli.add_option("--force-end", po.force_end_N, "... to (N)")->capture_default_str()->check(CLI::Range(1.0, 30.0));
  cli.add_option("--seed", seed, "Override sim.seed")->check(CLI::Range(0L, 1L << 40));

  return cmd.main(argc, argv, [&] {
    bench::check_arm_spec(arm_spec);
    if (!arm_spec.simulated() && seed >= 0)
      throw UsageError("--seed is the simulated bench's (sim.seed); with --arm " + arm_spec.arm + " give it to arm-sim");
    if (!arm_spec.simulated() && tip_option->count() > 0)
      throw UsageError("--tip shapes the simulated arm's touch probe; with --arm " + arm_spec.arm +
                       " the probe is what is mounted on the arm (its tool transform is in --config)");
    if (!(po.force_end_N > po.force_start_N)) throw UsageError("--force-end must be above --force-start");
    check_output_writable(cmd.output(), cmd.force());
    if (!map_file.empty()) {
      if (file_extension(map_file) != "png") throw UsageError(map_file + ": the map must be a .png file");
      check_output_writable(map_file, cmd.force());
    }
    ro.strategy = strategy == "paper" ? ribs::Strategy::kPaper : ribs::Strategy::kBisect;
    // Everything is read and checked before the arm moves.
    bench::ToolConfiguration tool_config = bench::read_tool_configuration(config_file, tip_link);
    scan::ScanConfig& config = tool_config.scan;
    bench::SimulatedBenchConfig& bench_config = tool_config.bench;
    if (seed >= 0) bench_config.seed = static_cast<std::uint64_t>(seed);
    config.contact.clearance_m = clearance_m;
    const plan::PlanningMesh pm = plan::read_planning_mesh(mesh_path);
    const mesh::MeshSurface surface(pm.mesh.vertices, pm.mesh.triangles, pm.mesh.normals);
    const nlohmann::json path_doc = io::read_json_file(path_file);
    io::validate_input_json(path_doc, "path", path_file);
    const auto rows = ribs::lateral_paths_from_path_json(path_doc, path_file);
    const robot::UrdfText urdf = scan::read_robot_urdf(robot_file);
    const control::RobotModel model = scan::load_robot_model(urdf, config);
    bench::apply_robot_defaults(tool_config, model.robot_name());

    sim::SimulatedArmOptions so = bench::simulated_arm_options(config, bench_config);
    so.images = false;
    if (tip_m > 0.0 && arm_spec.simulated()) {  // the touch probe: a small flat tip at the tool centre point
      so.contact.face_length_m = tip_m;
      so.contact.face_width_m = tip_m;
      so.contact.face_radius_m = 0.0;
    }
    const auto opened = bench::open_arm(arm_spec, urdf, config, so);
    arm::Arm& arm = opened->arm();  // each touch's run starts and releases it

    // The skin normal under a touch: the mesh normal averaged over the tip's neighbourhood.
    const ribs::NormalAt normal_at = [&](const Eigen::Vector3d& p) {
      const mesh::ClosestPoint c = surface.closest_point(p);
      Eigen::Vector3d n = surface.normal(c.face, c.barycentric);
      const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
      Eigen::Vector3d sum = n;
      for (const Eigen::Vector3d& d : {Eigen::Vector3d(u), Eigen::Vector3d(-u), Eigen::Vector3d(v), Eigen::Vector3d(-v)}) {
        const mesh::ClosestPoint q = surface.closest_point(c.position + 0.005 * d);
        sum += surface.normal(q.face, q.barycentric);
      }
      return Eigen::Vector3d(sum.normalized());
    };
    ProgressBar bar("touches", static_cast<std::size_t>(ro.max_probes));
    int touches = 0;
    const ribs::StiffnessProber prober = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                                             const Eigen::Vector3d& axis) {
      const auto m = scan::measure_stiffness(model, arm, config, p, n, axis, po);
      ++touches;
      bar.set(static_cast<std::size_t>(touches));
      char status[160];
      std::snprintf(status, sizeof status, "#%d (%.3f, %.3f, %.3f): %s k %.0f N/m", touches, p.x(), p.y(), p.z(),
                    ribs::to_string(m.status), m.stiffness_N_per_m);
      bar.set_status(status);
      log::debug("touch ", status, " ", m.detail);
      return m;
    };
    const ribs::RibDelineation result = ribs::delineate_ribs(rows, normal_at, prober, ro);
    bar.finish();
    for (const auto& note : result.notes) log::info(note);

    nlohmann::json inputs = {{"mesh", mesh_path},
                             {"sagittal_path", path_file},
                             {"arm", arm_spec.arm},
                             {"robot", robot_file.empty() ? "built-in Franka Panda" : robot_file},
                             {"config", config_file.empty() ? nlohmann::json() : nlohmann::json(config_file)},
                             {"tip_m", arm_spec.simulated() ? nlohmann::json(tip_m) : nlohmann::json()},
                             {"clearance_m", clearance_m},
                             {"force_ramp_N", {po.force_start_N, po.force_end_N}},
                             {"ramp_s", po.ramp_s},
                             {"seed", bench_config.seed}};
    nlohmann::json j = ribs::ribs_json(result, rows, ro, inputs);
    j["provenance"] = provenance().to_json();
    log::info(result.probe_count, " touches (", result.failed_count, " failed), ", result.probing_time_s,
              " s of probing; boundary: ", result.left.size(), " left, ", result.right.size(), " right points",
              result.k_rib ? "; k_rib " + std::to_string(static_cast<int>(*result.k_rib)) + " N/m" : "",
              result.k_soft ? ", k_soft " + std::to_string(static_cast<int>(*result.k_soft)) + " N/m" : "");
    if (!result.start)
      throw RuntimeFailure(path_file + ": no rib boundary: " +
                           (result.notes.empty() ? std::string("no soft row found") : result.notes.back()));
    if (!map_file.empty()) {
      const cv::Mat pic = ribs::render_stiffness_map(
          surface, result, rows,
          std::string("rib delineation (") + ribs::to_string(ro.strategy) + "): " +
              std::to_string(result.probe_count) + " touches, " + std::to_string(result.left.size() + result.right.size()) +
              " boundary points");
      AtomicOutput out(map_file, cmd.force());
      if (!cv::imwrite(out.temp_path(), pic)) throw RuntimeFailure(map_file + ": cannot write PNG");
      out.commit();
    }
    io::write_json_output(cmd.output(), j, "ribs", cmd.force());
  });
}
