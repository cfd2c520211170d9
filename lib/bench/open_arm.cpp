#include "bench/open_arm.h"

#include "core/errors.h"
#include "core/log.h"
#include "record/igtl_image_source.h"
#include "sai/redis_link.h"
#include "sim/bmode.h"

namespace robus::bench {
namespace {

class SimArm : public OpenedArm {
 public:
  SimArm(const robot::UrdfText& urdf, const sim::SimulatedArmOptions& o) : bench_(urdf, o) {
    images_ = &bench_.arm();  // the simulated arm is also the image source of its probe
  }
  arm::Arm& arm() override { return bench_.arm(); }
  sim::SimulatedArm* simulated_arm() override { return &bench_.arm(); }

 private:
  SimulatedBench bench_;
};

class RedisOpenedArm : public OpenedArm {
 public:
  explicit RedisOpenedArm(const sai::RedisArmOptions& o) : arm_(o) {}
  arm::Arm& arm() override { return arm_; }
  sai::RedisArm& redis_arm() { return arm_; }
  nlohmann::json summary_json() const override {
    nlohmann::json j = arm_.summary_json();
    if (const auto* igtl = dynamic_cast<const record::IgtlImageSource*>(owned_images_.get()))
      j["images"] = igtl->counters().to_json();
    return j;
  }

 private:
  sai::RedisArm arm_;
};

std::unique_ptr<RedisOpenedArm> open_redis_arm(const ArmSpec& spec, const robot::UrdfText& urdf,
                                               const scan::ScanConfig& config);

}  // namespace

void add_arm_options(Command& cmd, ArmSpec& spec) {
  auto& cli = cmd.cli();
  cli.add_option("--arm", spec.arm,
                 "Arm: sim (the simulated arm on the digital phantom) or redis://HOST[:PORT][/PREFIX] (a SAI/OpenSai "
                 "driver: Franka, KUKA, or robus's arm-sim); the password comes from --redis-password-file or "
                 "ROBUS_REDIS_PASSWORD, never from the URL")
      ->capture_default_str();
  cli.add_option("--robot-name", spec.robot_name, "SAI robot name in the Redis keys (sai::sensors::NAME::...)")
      ->capture_default_str();
  cli.add_option("--ft-link", spec.ft_link, "SAI F/T link name (...::ft_sensor::LINK::force)")->capture_default_str();
  cli.add_option("--redis-password-file", spec.password_file, "File whose first line is the Redis password");
  cli.add_flag("--lockstep", spec.lockstep,
               "Redis: step the driver once per command (arm-sim --lockstep): faster than real time, repeatable");
  cli.add_flag_callback("--no-driver-gravity", [&spec] { spec.driver_compensates_gravity = false; },
                        "Redis: the driver does not compensate gravity; the controller adds it to the torques");
  cli.add_option("--deadline-ms", spec.deadline_ms, "Redis, real time: a cycle's round trip must end this soon")
      ->capture_default_str()->check(CLI::Range(0.1, 100.0));
  cli.add_option("--max-missed", spec.max_missed_in_row, "Redis: stop after this many missed deadlines in a row")
      ->capture_default_str()->check(CLI::Range(1, 100000));
  cli.add_option("--images", spec.images,
                 "Ultrasound frames: igtl://HOST[:PORT] (a PLUS server, arm-sim --igtl-port), or none (default: the "
                 "simulated probe with --arm sim, none with a Redis arm)");
  cli.add_option("--image-name", spec.image_name, "--images: the IMAGE device name to take (default: any)");
  cli.add_option("--image-rate", spec.image_rate_hz, "--images: the frame rate announced for the recording (Hz)")
      ->check(CLI::Range(0.1, 1000.0));
  cli.add_option("--image-size", spec.image_size, "--images: the frame size WxH (other sizes are skipped)");
  cli.add_option("--rt-priority", spec.rt_priority,
                 "Redis, real time: SCHED_FIFO priority of the control loop (0: the normal scheduler)")
      ->capture_default_str()->check(CLI::Range(0, 99));
}

void check_arm_spec(const ArmSpec& spec) {
  if (!spec.images.empty() && spec.images != "none") record::parse_igtl_image_url(spec.images, "--images");
  if (!spec.image_size.empty()) record::parse_image_size(spec.image_size, "--image-size");
  if (spec.simulated()) {
    if (spec.lockstep) throw UsageError("--lockstep is for a Redis arm (arm-sim --lockstep), not --arm sim");
    return;
  }
  if (spec.arm.rfind("redis://", 0) != 0)
    throw UsageError("--arm " + spec.arm + ": expected sim or redis://HOST[:PORT][/PREFIX]");
  sai::parse_redis_url(spec.arm, "--arm");
  if (spec.robot_name.empty() || spec.robot_name.find_first_of(" :") != std::string::npos)
    throw UsageError("--robot-name '" + spec.robot_name + "': a SAI robot name has no spaces or colons");
}

std::unique_ptr<OpenedArm> open_arm(const ArmSpec& spec, const robot::UrdfText& urdf, const scan::ScanConfig& config,
                                    const sim::SimulatedArmOptions& sim_options) {
  check_arm_spec(spec);
  std::unique_ptr<OpenedArm> opened;
  std::function<double()> clock;
  if (spec.simulated()) {
    auto sim_arm = std::make_unique<SimArm>(urdf, sim_options);
    sim::SimulatedArm* a = sim_arm->simulated_arm();
    clock = [a] { return a->time(); };  // read between cycles only: the simulated arm has one thread
    opened = std::move(sim_arm);
  } else {
    auto redis = open_redis_arm(spec, urdf, config);
    sai::RedisArm* a = &redis->redis_arm();
    clock = [a] { return a->clock_now(); };
    opened = std::move(redis);
  }
  if (spec.images == "none") {
    opened->images_ = nullptr;
  } else if (!spec.images.empty()) {
    record::IgtlImageOptions io = record::parse_igtl_image_url(spec.images, "--images");
    io.image_name = spec.image_name;
    io.rate_hz = spec.image_rate_hz > 0 ? spec.image_rate_hz : sim_options.image_rate_hz;
    io.width = sim_options.probe.width_px;
    io.height = sim_options.probe.height_px;
    if (!spec.image_size.empty()) std::tie(io.width, io.height) = record::parse_image_size(spec.image_size, "--image-size");
    io.image_to_probe = config.image_to_probe ? config.image_to_probe->matrix()
                                              : sim::probe_image_calibration(sim_options.probe).image_to_probe;
    if (!config.image_to_probe)
      log::info("--images: the frames are placed with the simulated probe's calibration (image_to_probe in the "
                "scan configuration gives a scanner's)");
    io.now = clock;
    opened->owned_images_ = std::make_unique<record::IgtlImageSource>(io);
    opened->images_ = opened->owned_images_.get();
    log::info("ultrasound frames from ", spec.images, " (", io.width, "x", io.height, " at about ", io.rate_hz, " Hz)");
  }
  return opened;
}

namespace {

std::unique_ptr<RedisOpenedArm> open_redis_arm(const ArmSpec& spec, const robot::UrdfText& urdf,
                                               const scan::ScanConfig& config) {
  sai::RedisArmOptions o;
  o.endpoint = sai::parse_redis_url(spec.arm, "--arm");
  o.endpoint.password = sai::redis_password(spec.password_file);
  o.keys.robot = spec.robot_name;
  o.keys.ft_link = spec.ft_link;
  o.lockstep = spec.lockstep;
  o.deadline_s = 1e-3 * spec.deadline_ms;
  o.max_missed_in_row = spec.max_missed_in_row;
  o.gravity_compensated = spec.driver_compensates_gravity;
  o.rt_priority = spec.rt_priority;
  o.expected_robot = robot::load_serial_chain(urdf.text, robot::SerialChainOptions{config.tip_link}).robot_name;
  try {
    auto opened = std::make_unique<RedisOpenedArm>(o);
    const arm::ArmInfo info = opened->arm().info();
    log::info("arm: ", info.robot, " through ", info.transport, ", driven by ", info.driver);
    if (!config.calibration_given)
      log::warn("the scan configuration gives no phantom_in_base: the simulated bench's placement is used, which "
                "is right only for arm-sim");
    return opened;
  } catch (const sai::TransportError& e) {
    throw RuntimeFailure(e.what());
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

}  // namespace
}  // namespace robus::bench
