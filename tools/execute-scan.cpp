// execute-scan: follow a planned sweep, or replay an expert's session, with the unified
// motion/force controller on an arm (the simulated arm on the digital phantom by default), and
// record the scan as a session file.
#include <cstdio>
#include <memory>

#include "bench/open_arm.h"
#include "bench/simulated_bench.h"
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "io/session.h"
#include "record/clock.h"
#include "record/igtl_live_server.h"
#include "scan/preflight.h"
#include "scan/reference_trajectory.h"
#include "scan/robot_loader.h"
#include "scan/scan_observer.h"
#include "scan/scan_runner.h"

namespace {

// --serve-igtl: the runner's recorded samples and new frames go to the live OpenIGTLink server,
// the probe pose in the robot base frame (the server's Reference frame). Both calls only queue.
class LiveIgtlView : public robus::scan::ScanObserver {
 public:
  explicit LiveIgtlView(robus::record::IgtlLiveServer& server) : server_(server) {}
  void on_sample(double t, const Eigen::Isometry3d& probe_in_base) override { server_.publish_pose(t, probe_in_base); }
  void on_frame(const robus::arm::UltrasoundFrame& frame, const Eigen::Isometry3d& probe_in_base) override {
    server_.publish_frame(frame, probe_in_base);
  }

 private:
  robus::record::IgtlLiveServer& server_;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace robus;
  Command cmd("execute-scan",
              "Follow a planned sweep (PATH.json) or replay an expert session with Khatib's unified "
              "motion/force controller, and record the scan as a session file.");
  std::string path_file, replay_file, robot_file, tip_link, config_file, summary_file;
  double beta = -1.0, record_rate = -1.0;
  bool no_images = false, print_config = false;
  long seed = -1;
  int serve_igtl = -1;
  std::string serve_igtl_host = "127.0.0.1";
  cmd.cli().add_option("PATH", path_file, "Planned sweep from plan-sweep serpentine (PATH.json)");
  cmd.cli().add_option("--replay", replay_file,
                       "Replay an expert session instead: pose from its probe_pose, contact direction by POD of "
                       "its wrench, F_d = the expert's force");
  cmd.add_output("Scan session (.h5)", false, "");
  bench::ArmSpec arm_spec;
  bench::add_arm_options(cmd, arm_spec);
  cmd.cli().add_option("--robot", robot_file, "URDF of the arm (default: the built-in Franka Panda)");
  cmd.cli().add_option("--tip-link", tip_link,
                 "The URDF link the probe is mounted on (overrides tip_link of --config; default: the tree's single leaf)");
  cmd.cli().add_option("--config", config_file, "Scan configuration JSON (schemas/scan-config.schema.json)");
  cmd.cli().add_option("--summary", summary_file, "Write the tracking summary JSON (- for stdout)");
  cmd.cli().add_option("--beta", beta, "Override force_modulation.beta_per_m (0 disables modulation)")
      ->check(CLI::Range(0.0, 1e6));
  cmd.cli().add_option("--record-rate", record_rate, "Override record_rate_hz of the robot streams")
      ->check(CLI::Range(1.0, 1000.0));
  cmd.cli().add_flag("--no-images", no_images, "Do not simulate or record B-mode images");
  cmd.cli().add_option("--seed", seed, "Override sim.seed")->check(CLI::Range(0L, 1L << 40));
  cmd.cli().add_option("--serve-igtl", serve_igtl,
                       "Serve the scan live over OpenIGTLink on this port (18944: 3D Slicer's default; 0: any free "
                       "port): TRANSFORM ProbeToReference and IMAGE Image_Reference, Reference = the robot base "
                       "frame, mm (docs/slicer.md)")
      ->check(CLI::Range(0, 65535));
  cmd.cli().add_option("--serve-igtl-host", serve_igtl_host, "Address the --serve-igtl server listens on")
      ->capture_default_str();
  cmd.cli().add_flag("--print-config", print_config,
                     "Print the effective configuration (defaults, --config and overrides) as JSON to stdout and exit");

  return cmd.main(argc, argv, [&] {
    if (!print_config && path_file.empty() == replay_file.empty())
      throw UsageError("give either PATH.json or --replay SESSION.h5");
    bench::check_arm_spec(arm_spec);
    if (!arm_spec.simulated() && seed >= 0)
      throw UsageError("--seed is the simulated bench's (sim.seed); with --arm " + arm_spec.arm + " give it to arm-sim");
    if (!arm_spec.simulated())
      mark_not_reproducible("the arm is another process (" + arm_spec.arm +
                            "): what it senses, and when, depends on it and on the machine");
    // Everything is validated before the arm moves.
    bench::ToolConfiguration tool_config = bench::read_tool_configuration(config_file, tip_link);
    scan::ScanConfig& config = tool_config.scan;
    bench::SimulatedBenchConfig& bench_config = tool_config.bench;
    if (beta >= 0.0) config.modulation.beta = beta;
    if (record_rate > 0.0) config.record_rate_hz = record_rate;
    if (no_images) bench_config.images = false;
    if (seed >= 0) bench_config.seed = static_cast<std::uint64_t>(seed);
    // The arm decides some defaults (friction), so the effective configuration is the one after them.
    const robot::UrdfText urdf = scan::read_robot_urdf(robot_file);
    const control::RobotModel model = scan::load_robot_model(urdf, config);
    bench::apply_robot_defaults(tool_config, model.robot_name());
    if (print_config) {
      io::write_json_output("-", bench::effective_config_json(config, bench_config), "scan-config", false);
      return;
    }
    if (cmd.output().empty()) throw UsageError("-o SCAN.h5 is required");
    if (file_extension(cmd.output()) != "h5") throw UsageError("-o must name a .h5 session file");
    check_output_writable(cmd.output(), cmd.force());
    if (!summary_file.empty() && summary_file != "-") check_output_writable(summary_file, cmd.force());
    scan::ReferenceTrajectory reference;
    if (!path_file.empty()) {
      int saturated = 0;
      reference = scan::read_path_reference(path_file, config.safety.force_cap_N, &saturated);
      if (saturated > 0)
        log::warn(saturated, " waypoint forces above the ", config.safety.force_cap_N, " N cap were saturated");
    } else {
      io::SessionRequirements req;
      req.probe_pose = req.wrench = true;
      req.skip_pixels = true;
      reference = scan::session_reference(io::read_session(replay_file, req), replay_file, config.replay);
    }
    log::info("reference: ", reference.samples.size(), " poses, ", reference.duration(), " s, ", reference.legs,
              reference.source == "path" ? " legs" : " contact episodes");

    const auto opened = bench::open_arm(arm_spec, urdf, config, bench::simulated_arm_options(config, bench_config));
    arm::Arm& arm = opened->arm();

    const scan::PreflightResult pre = scan::preflight(model, reference, config, arm.joint_state().q);
    log::info("preflight: ", pre.poses_checked, " poses reachable (worst ", 1e3 * pre.worst_position_error_m,
              " mm), closest joint margin ", pre.min_joint_margin_rad, " rad, largest posture step ",
              pre.max_posture_step_rad, " rad at ", pre.max_posture_step_t, " s");
    if (pre.branch_changes > 0)
      log::warn("preflight: no joint path on one branch of the redundancy; the arm must reconfigure ",
                pre.branch_changes, " time(s), first at ", pre.first_branch_change, " (t = ", pre.first_branch_change_t,
                " s), and may stop at a joint limit there");

    // The live view: its queues hold frames of the size the image source announces.
    std::unique_ptr<record::IgtlLiveServer> live;
    std::unique_ptr<LiveIgtlView> live_view;
    if (serve_igtl >= 0) {
      record::IgtlLiveOptions lo;
      lo.host = serve_igtl_host;
      lo.port = serve_igtl;
      const arm::ImageSource* images = no_images ? nullptr : opened->images();
      const arm::UltrasoundStreamInfo stream = images ? images->stream_info() : arm::UltrasoundStreamInfo{};
      lo.frame_width = stream.present ? stream.width : 0;
      lo.frame_height = stream.present ? stream.height : 0;
      // Message timestamps in UNIX time, as PLUS sends them: the arm clock's zero mapped to now.
      lo.timestamp_offset_s = record::realtime_now() - arm.joint_state().t;
      live = std::make_unique<record::IgtlLiveServer>(lo);
      live_view = std::make_unique<LiveIgtlView>(*live);
      log::info("serving the scan over OpenIGTLink on ", live->host(), ":", live->port());
    }

    ProgressBar bar("scan", 1000);
    scan::ScanRunner runner(model, config, reference, pre);
    scan::ScanRunOptions run_options;
    run_options.images = no_images ? nullptr : opened->images();
    run_options.observer = live_view.get();
    run_options.progress = [&](const scan::ScanProgress& p) {
      bar.set(static_cast<std::size_t>(1000.0 * p.fraction));
      char status[160];
      std::snprintf(status, sizeof status, "%s leg %d/%d  F %.1f/%.1f N  e %.1f mm  t %.0f s",
                    scan::to_string(p.phase), p.leg + 1, p.legs, p.force_N, p.desired_force_N,
                    1e3 * p.position_error_m, p.t_s);
      bar.set_status(status);
    };
    scan::ScanResult result = runner.run(arm, run_options);
    bar.finish();
    if (live) live->stop();  // what is queued goes out, then the clients are closed

    io::Session session = std::move(result.session);
    session.metadata["configuration"] = bench::effective_config_json(config, bench_config);
    const arm::ArmInfo info = arm.info();
    session.metadata["arm"] = {{"transport", info.transport}, {"robot", info.robot}, {"driver", info.driver},
                               {"deterministic", info.deterministic}};
    io::write_session(cmd.output(), session, cmd.force());
    if (!summary_file.empty()) {
      nlohmann::json summary = scan::scan_summary_json(result, reference, config);
      summary["arm"] = session.metadata["arm"];
      if (const nlohmann::json transport = opened->summary_json(); !transport.is_null())
        summary["arm"]["link"] = transport;
      if (live) summary["igtl_live"] = live->counters().to_json();
      io::write_json_output(summary_file, summary, "scan-summary", cmd.force());
    }
    const auto& pe = result.position_error_m.mean;
    const auto& fe = result.force_error_N.mean;
    log::info("scan: ", result.cycles, " cycles, ", result.duration_s, " s in ", result.wall_s, " s wall (",
              result.wall_s > 0 ? result.duration_s / result.wall_s : 0.0, "x real time), ", result.images,
              " images; mean position error [", 1e3 * pe.x(), ", ", 1e3 * pe.y(), ", ", 1e3 * pe.z(),
              "] mm, force error [", fe.x(), ", ", fe.y(), ", ", fe.z(), "] N, peak force ", result.peak_force_N, " N");
    if (live)
      log::info("OpenIGTLink: ", live->counters().transforms_sent.load(), " TRANSFORMs and ",
                live->counters().images_sent.load(), " IMAGEs sent to ", live->counters().clients_accepted.load(),
                " client(s); ", live->counters().transforms_dropped.load() + live->counters().images_dropped.load(),
                " dropped at a full queue");
    if (result.safety_stop) throw SafetyStop(result.stop_reason + " (session saved to " + cmd.output() + ")");
    if (!result.completed) throw RuntimeFailure(result.stop_reason + " (session saved to " + cmd.output() + ")");
  });
}
