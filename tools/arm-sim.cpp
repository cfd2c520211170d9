// arm-sim: the simulated bench (MuJoCo plant on the digital phantom, wrist F/T, B-mode probe) as
// a driver process behind the SAI Redis keys, for execute-scan / probe-ribs --arm redis://...
// Prints one JSON line when it serves ({"ready", "igtl_port", "keys"}), runs until SIGINT or
// SIGTERM (or --duration), then writes its summary.
#include <iostream>

#include "bench/arm_sim_driver.h"
#include "bench/simulated_bench.h"
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "core/stop_signals.h"
#include "io/json_schema.h"
#include "sai/realtime.h"
#include "sai/redis_link.h"
#include "scan/robot_loader.h"
#include "scan/scan_config.h"

using namespace robus;

int main(int argc, char** argv) {
  Command cmd("arm-sim",
              "The simulated arm on the digital phantom as a SAI Redis driver process: serves the joint state, "
              "F/T and command keys at 1 kHz (or in lock step) and the B-mode frames over OpenIGTLink.");
  auto& cli = cmd.cli();
  cmd.add_output("Where the ready line goes (- = stdout)", false, "-");
  std::string redis_url, robot_file, tip_link, config_file, summary_file, password_file;
  std::vector<std::string> injects;
  bench::ArmSimOptions o;
  double watchdog_ms = 1e3 * o.watchdog_s, tip_m = 0.0;
  long seed = -1;
  bool no_images = false;
  int rt_priority = 20;
  cli.add_option("--redis", redis_url, "Redis server to serve the keys on: redis://HOST[:PORT][/PREFIX]")->required();
  cli.add_option("--robot", robot_file, "URDF of the arm (default: the built-in Franka Panda)");
  cli.add_option("--tip-link", tip_link, "The URDF link the probe is mounted on (overrides tip_link of --config)");
  cli.add_option("--config", config_file,
                 "Scan configuration JSON: its sim section (plant, images, seed), tool and phantom_in_base");
  cli.add_option("--robot-name", o.keys.robot, "SAI robot name in the keys")->capture_default_str();
  cli.add_option("--ft-link", o.keys.ft_link, "SAI F/T link name in the keys")->capture_default_str();
  cli.add_option("--redis-password-file", password_file, "File whose first line is the Redis password");
  cli.add_option("--igtl-port", o.igtl_port, "Serve the B-mode frames over OpenIGTLink on this port (0: any free; "
                 "-1: none)")->capture_default_str()->check(CLI::Range(-1, 65535));
  cli.add_option("--inject", injects,
                 "Fault KIND@T, T in s after the first command: ft-dropout, ft-nan, ft-freeze, state-nan, "
                 "latency:MS, drop-commands, image-loss, disconnect (repeatable)");
  cli.add_flag("--lockstep", o.lockstep, "One physics step per command received (tests: faster than real time, repeatable)");
  cli.add_option("--watchdog-ms", watchdog_ms, "Hold the arm when no fresh command came for this long")
      ->capture_default_str()->check(CLI::Range(1.0, 1000.0));
  cli.add_option("--lockstep-wait", o.lockstep_wait_s,
                 "Lock step: a controller that sends no step request for this long (s, wall clock) has gone: "
                 "hold the arm, in real time")
      ->capture_default_str()->check(CLI::Range(0.05, 60.0));
  cli.add_option("--duration", o.duration_s, "Stop after this much arm time (s; 0: until SIGINT/SIGTERM)")
      ->capture_default_str()->check(CLI::Range(0.0, 1e6));
  cli.add_option("--tip", tip_m, "A flat square touch tip of this side (m) instead of the transducer's face")
      ->check(CLI::Range(0.0, 0.05));
  cli.add_option("--seed", seed, "Override sim.seed")->check(CLI::Range(0L, 1L << 40));
  cli.add_flag("--no-images", no_images, "Do not simulate or serve B-mode frames");
  bool no_gravity = false;
  cli.add_flag("--no-gravity-compensation", no_gravity,
               "The simulated driver does not compensate gravity (the controller must: execute-scan --no-driver-gravity)");
  cli.add_option("--rt-priority", rt_priority,
                 "Real time: SCHED_FIFO priority of the 1 kHz loop (0: the normal scheduler)")->capture_default_str()
      ->check(CLI::Range(0, 99));
  cli.add_option("--summary", summary_file, "Write the driver's summary JSON at the end (- for stdout)");

  return cmd.main(argc, argv, [&] {
    o.endpoint = sai::parse_redis_url(redis_url, "--redis");
    o.endpoint.password = sai::redis_password(password_file);
    o.watchdog_s = 1e-3 * watchdog_ms;
    for (const std::string& spec : injects) o.faults.push_back(bench::parse_fault(spec));
    if (!summary_file.empty() && summary_file != "-") check_output_writable(summary_file, cmd.force());
    bench::ToolConfiguration tool_config = bench::read_tool_configuration(config_file, tip_link);
    scan::ScanConfig& config = tool_config.scan;
    bench::SimulatedBenchConfig& bench_config = tool_config.bench;
    if (seed >= 0) bench_config.seed = static_cast<std::uint64_t>(seed);
    if (no_images) bench_config.images = false;
    const robot::UrdfText urdf = scan::read_robot_urdf(robot_file);
    const control::RobotModel model = scan::load_robot_model(urdf, config);  // the controller's checks
    bench::apply_robot_defaults(tool_config, model.robot_name());
    sim::SimulatedArmOptions so = bench::simulated_arm_options(config, bench_config);
    if (tip_m > 0.0) {
      so.contact.face_length_m = tip_m;
      so.contact.face_width_m = tip_m;
      so.contact.face_radius_m = 0.0;
      so.images = false;
    }
    if (o.igtl_port < 0) so.images = false;
    so.compensate_gravity = !no_gravity;

    std::unique_ptr<bench::ArmSimDriver> driver;
    try {
      driver = std::make_unique<bench::ArmSimDriver>(urdf, so, o);
    } catch (const sai::TransportError& e) {
      throw RuntimeFailure(e.what());
    }
    const std::atomic<bool>& stop = stop_on_signals();
    {
      const nlohmann::json ready = {{"ready", true},
                                    {"redis", o.endpoint.describe()},
                                    {"lockstep", o.lockstep},
                                    {"igtl_port", driver->igtl_port()}};
      if (cmd.output() == "-") std::cout << ready.dump() << std::endl;  // flushed: a test waits for it
      else write_text_output(cmd.output(), ready.dump() + "\n", true);
    }
    log::info("serving ", o.endpoint.describe(), " (robot ", o.keys.robot, o.lockstep ? ", lock step" : ", 1 kHz real time",
              driver->igtl_port() >= 0 ? ", images on OpenIGTLink port " + std::to_string(driver->igtl_port()) : "", ")");
    if (!o.lockstep) {
      mark_not_reproducible("the physics is stepped by the wall clock at 1 kHz (without --lockstep)");
      const std::string why = sai::use_realtime_priority(rt_priority);
      if (!why.empty()) log::warn("no real-time priority for the 1 kHz loop (", why, ")");
    }
    std::string failure;
    try {
      driver->run(stop);
    } catch (const sai::TransportError& e) {
      failure = e.what();
    }
    nlohmann::json summary = driver->summary_json();
    summary["stopped_by"] = failure.empty() ? (stop ? "signal" : "duration") : "redis failure: " + failure;
    summary["provenance"] = provenance().to_json();
    if (!summary_file.empty()) io::write_json_output(summary_file, summary, "arm-sim-summary", cmd.force());
    log::info("arm-sim: ", summary["cycles"], " cycles, peak force ", summary["peak_force_N"], " N, ",
              summary["watchdog_trips"], " watchdog trip(s)");
    if (!failure.empty()) throw RuntimeFailure(failure);
  });
}
