#include "bench/arm_sim_driver.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>
#include <regex>
#include <thread>

#include <opencv2/core.hpp>

#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "record/igtl_live_server.h"
#include "record/peers.h"
#include "sai/cycle_timing.h"
#include "sai/driver_link.h"
#include "sai/redis_arm.h"
#include "sim/bmode.h"
#include "sim/phantom.h"

namespace robus::bench {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPi = 3.14159265358979323846;

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

enum class Mode { kWaiting, kRunning, kHold };

// The commands received, for the latency fault: the newest one at least `latency` old is applied.
struct DelayedCommand {
  double t = 0.0;
  arm::Vector7d tau = arm::Vector7d::Zero();
  long long counter = -1;
};

struct FaultRecord {
  Fault fault;
  bool injected = false;
  double injected_t = -1.0;      // arm time (since the first command)
  double released_t = -1.0;      // the arm left the controller's command (hold or release)
  double rest_t = -1.0;          // ... and came to rest
  double peak_force_after_N = 0.0;
};

}  // namespace

const char* to_string(FaultKind k) {
  switch (k) {
    case FaultKind::kFtDropout: return "ft-dropout";
    case FaultKind::kFtNan: return "ft-nan";
    case FaultKind::kFtFreeze: return "ft-freeze";
    case FaultKind::kStateNan: return "state-nan";
    case FaultKind::kLatency: return "latency";
    case FaultKind::kDropCommands: return "drop-commands";
    case FaultKind::kImageLoss: return "image-loss";
    case FaultKind::kDisconnect: return "disconnect";
  }
  return "?";
}

Fault parse_fault(const std::string& spec) {
  static const std::regex re(R"(^([a-z-]+)(?::([0-9]+(?:\.[0-9]*)?))?@([0-9]+(?:\.[0-9]*)?)$)");
  std::smatch m;
  if (!std::regex_match(spec, m, re))
    throw UsageError("--inject " + spec + ": expected KIND@T (T in seconds after the first command), or latency:MS@T");
  Fault f;
  const std::string kind = m[1];
  bool known = false;
  for (FaultKind k : {FaultKind::kFtDropout, FaultKind::kFtNan, FaultKind::kFtFreeze, FaultKind::kStateNan,
                      FaultKind::kLatency, FaultKind::kDropCommands, FaultKind::kImageLoss, FaultKind::kDisconnect})
    if (kind == to_string(k)) {
      f.kind = k;
      known = true;
    }
  if (!known)
    throw UsageError("--inject " + spec + ": unknown fault '" + kind +
                     "' (ft-dropout, ft-nan, ft-freeze, state-nan, latency:MS, drop-commands, image-loss, disconnect)");
  if ((f.kind == FaultKind::kLatency) != m[2].matched)
    throw UsageError("--inject " + spec + ": only latency takes a value (latency:MS@T)");
  if (m[2].matched) f.latency_s = std::stod(m[2]) * 1e-3;
  if (f.latency_s > 1.0) throw UsageError("--inject " + spec + ": latency above 1000 ms");
  f.at_s = std::stod(m[3]);
  return f;
}

struct ArmSimDriver::State {
  ArmSimOptions o;
  sim::Phantom phantom;
  std::unique_ptr<sim::SimulatedArm> arm;
  robot::SerialChain limits_chain;  // the joint limits and efforts the driver enforces
  sai::DriverLink link;
  // Images: rendered on the OpenIGTLink server's thread from the newest probe pose.
  std::mutex pose_mutex;
  Eigen::Isometry3d probe_in_phantom = Eigen::Isometry3d::Identity(), probe_in_base = Eigen::Isometry3d::Identity();
  std::unique_ptr<sim::BModeSimulator> bmode;
  std::unique_ptr<record::IgtlServerPeer> igtl;  // real time
  std::unique_ptr<record::IgtlLiveServer> live;  // lock step
  double image_rate_hz = 7.0, next_image_t = 0.0;
  std::uint64_t frames = 0;
  cv::Mat frame_buffer;
  std::atomic<bool> images_lost{false};
  // The driver's state.
  Mode mode = Mode::kWaiting;
  std::string status = "waiting", session;
  sai::DriverCommand cmd;
  long long last_counter = -1, applied_counter = -1, state_counter = 0;
  std::string last_text;
  double t = 0.0;                 // arm (physics) time
  double t_first = -1.0;          // the first command
  double last_fresh_t = 0.0;
  bool controller_was_running = false;
  arm::Vector7d applied = arm::Vector7d::Zero();  // the controller's command in force
  arm::Vector7d hold_q = arm::Vector7d::Zero(), hold_from = arm::Vector7d::Zero();
  double hold_t = 0.0;
  std::array<DelayedCommand, 1024> delayed{};
  std::size_t delayed_head = 0, delayed_count = 0;
  std::optional<std::array<double, 6>> frozen_ft;
  bool disconnected = false;
  // Figures.
  std::uint64_t cycles = 0, watchdog_trips = 0, sessions = 0, overruns = 0, malformed = 0;
  std::vector<double> hold_latency_s;
  struct HoldRecord {
    double t = 0.0;          // arm time
    std::string reason;
    double rest_t = -1.0;    // the arm at rest after it
  };
  std::vector<HoldRecord> holds;
  double peak_force_N = 0.0;
  std::vector<FaultRecord> faults;
  sai::CycleTiming timing;

  State(const robot::UrdfText& urdf, const sim::SimulatedArmOptions& ao, const ArmSimOptions& options)
      : o(options),
        limits_chain(robot::load_serial_chain(urdf.text, robot::SerialChainOptions{ao.tip_link})),
        link(options.endpoint, options.keys,
             std::chrono::microseconds(static_cast<long long>(1e6 * std::max(1.0, options.lockstep_wait_s + 1.0)))) {
    sim::SimulatedArmOptions plant = ao;
    plant.images = false;  // rendered off the physics thread, below
    arm = std::make_unique<sim::SimulatedArm>(urdf.text, phantom, plant);
    for (const Fault& f : o.faults) faults.push_back({f});
    if (o.igtl_port >= 0 && ao.images) {
      bmode = std::make_unique<sim::BModeSimulator>(phantom, ao.probe, ao.seed);
      image_rate_hz = ao.image_rate_hz;
      if (o.lockstep)
        start_arm_time_images(ao);
      else
        start_wall_clock_images(ao);
    }
  }

  // Lock step: frames rendered on the physics thread at the arm's own times (the same frames
  // and as many per arm second as in process), handed to the OpenIGTLink server's queue.
  void start_arm_time_images(const sim::SimulatedArmOptions& ao) {
    record::IgtlLiveOptions lo;
    lo.host = "127.0.0.1";
    lo.port = o.igtl_port;
    lo.transform_name = o.pose_name;
    lo.image_name = o.image_name;
    lo.frame_width = ao.probe.width_px;
    lo.frame_height = ao.probe.height_px;
    lo.frame_slots = 16;
    live = std::make_unique<record::IgtlLiveServer>(lo);
  }

  // Real time: frames rendered on the server's own thread at the wall clock's times (rendering
  // takes longer than a cycle), from the newest probe pose.
  void start_wall_clock_images(const sim::SimulatedArmOptions& ao) {
    record::IgtlPeerOptions po;
    po.port = o.igtl_port;
    po.pose_rate_hz = 30.0;
    po.pose_name = o.pose_name;
    po.image_rate_hz = ao.image_rate_hz;
    po.image_width = ao.probe.width_px;
    po.image_height = ao.probe.height_px;
    po.image_spacing_mm = 1e3 * bmode->spacing_x_m();
    po.image_name = o.image_name;
    po.image_gate = [this](double) { return !images_lost.load(); };
    igtl = std::make_unique<record::IgtlServerPeer>(
        po,
        [this](double) -> std::optional<Eigen::Isometry3d> {
          std::lock_guard<std::mutex> lock(pose_mutex);
          return probe_in_base;
        },
        [this, w = ao.probe.width_px, h = ao.probe.height_px](double, std::uint64_t k, std::uint8_t* pixels) {
          Eigen::Isometry3d pose;
          {
            std::lock_guard<std::mutex> lock(pose_mutex);
            pose = probe_in_phantom;
          }
          cv::Mat frame;
          bmode->render(pose, k, frame);
          if (frame.rows == h && frame.cols == w && frame.type() == CV_8UC1)
            for (int r = 0; r < h; ++r) std::memcpy(pixels + static_cast<std::size_t>(r) * w, frame.ptr(r), w);
        });
  }

  void publish_arm_time_image() {
    if (!live) return;
    const Eigen::Isometry3d pose = arm->probe_in_base();
    live->publish_pose(t, pose);
    if (t + 1e-12 < next_image_t) return;
    next_image_t += 1.0 / image_rate_hz;
    const std::uint64_t k = frames++;
    if (images_lost.load()) return;
    bmode->render(arm->probe_in_phantom(), k, frame_buffer);
    arm::UltrasoundFrame f;
    f.t = t;
    f.index = k;
    f.width = frame_buffer.cols;
    f.height = frame_buffer.rows;
    f.pixels = frame_buffer.ptr<std::uint8_t>(0);
    f.spacing_x_m = bmode->spacing_x_m();
    f.spacing_y_m = bmode->spacing_y_m();
    f.image_to_probe = bmode->image_to_probe();
    live->publish_frame(f, pose);
  }

  bool fault_active(FaultKind k) const {
    if (t_first < 0) return false;
    for (const FaultRecord& f : faults)
      if (f.fault.kind == k && t - t_first >= f.fault.at_s) return true;
    return false;
  }
  double active_latency() const {
    double l = 0.0;
    if (t_first < 0) return l;
    for (const FaultRecord& f : faults)
      if (f.fault.kind == FaultKind::kLatency && t - t_first >= f.fault.at_s) l = std::max(l, f.fault.latency_s);
    return l;
  }

  void note_faults() {
    if (t_first < 0) return;
    for (FaultRecord& f : faults) {
      if (!f.injected && t - t_first >= f.fault.at_s) {
        f.injected = true;
        f.injected_t = t - t_first;
        log::info("arm-sim: injecting ", to_string(f.fault.kind), " at ", f.injected_t, " s");
        if (f.fault.kind == FaultKind::kImageLoss) images_lost = true;
        if (f.fault.kind == FaultKind::kDisconnect && !disconnected) {
          disconnected = true;
          const int n = link.kill_clients(sai::controller_client_name(o.endpoint.prefix));
          log::info("arm-sim: closed ", n, " controller connection(s)");
        }
      }
      if (!f.injected) continue;
      const double force = arm->contact().force_on_probe.norm();
      if (f.released_t < 0) f.peak_force_after_N = std::max(f.peak_force_after_N, force);
      if (f.released_t < 0 && mode != Mode::kRunning) f.released_t = t - t_first;
      if (f.released_t >= 0 && f.rest_t < 0 && arm->joint_state().dq.cwiseAbs().maxCoeff() < 0.02)
        f.rest_t = t - t_first;
    }
  }

  // What the driver publishes this cycle, with the faults applied.
  sai::DriverSensors sensors(std::array<double, 7>& q, std::array<double, 6>& ft) {
    const arm::JointState js = arm->joint_state();
    const arm::ForceTorque w = arm->wrench();
    for (int i = 0; i < 7; ++i) q[static_cast<std::size_t>(i)] = js.q[i];
    for (int i = 0; i < 3; ++i) {
      ft[static_cast<std::size_t>(i)] = w.force[i];
      ft[static_cast<std::size_t>(3 + i)] = w.torque[i];
    }
    if (fault_active(FaultKind::kStateNan)) q.fill(std::numeric_limits<double>::quiet_NaN());
    if (fault_active(FaultKind::kFtNan)) ft.fill(std::numeric_limits<double>::quiet_NaN());
    if (fault_active(FaultKind::kFtFreeze)) {
      if (!frozen_ft) frozen_ft = ft;
      ft = *frozen_ft;
    }
    sai::DriverSensors s;
    s.q = q.data();
    s.dq = arm_state_dq.data();
    s.tau = arm_state_tau.data();
    for (int i = 0; i < 7; ++i) {
      arm_state_dq[static_cast<std::size_t>(i)] = js.dq[i];
      arm_state_tau[static_cast<std::size_t>(i)] = js.tau[i];
    }
    if (!fault_active(FaultKind::kFtDropout)) {
      s.force = ft.data();
      s.moment = ft.data() + 3;
    }
    s.state_counter = ++state_counter;
    s.applied_command_counter = applied_counter;
    s.status = &status;
    return s;
  }
  std::array<double, 7> arm_state_dq{}, arm_state_tau{};

  void enter_hold(const std::string& reason) {
    mode = Mode::kHold;
    hold_q = arm->joint_state().q;
    hold_from = applied;
    hold_t = t;
    status = "hold:" + session + ":" + reason;
    holds.push_back({t, reason, -1.0});
    log::warn("arm-sim: holding the arm at ", t, " s: ", reason);
  }
  void enter_waiting() {
    mode = Mode::kWaiting;
    hold_q = arm->joint_state().q;
    hold_from = applied;
    hold_t = t;
    status = "waiting";
  }

  // The command just read: what the driver does with it. True when it was a fresh command.
  bool take_command() {
    if (!cmd.session.empty() && cmd.session != session) {
      session = cmd.session;
      ++sessions;
      last_counter = cmd.counter;  // the new controller's first command is judged from now on
      last_text = cmd.text;
      if (mode == Mode::kHold) log::info("arm-sim: a new controller (", session, "): the hold is lifted");
      enter_waiting();
      return false;
    }
    if (cmd.malformed) {
      ++malformed;
      if (mode == Mode::kRunning) enter_hold("malformed command");
      return false;
    }
    const bool changed = cmd.counter >= 0 ? cmd.counter != last_counter : cmd.text != last_text;
    const bool fresh = cmd.present && changed && cmd.controller_running && !fault_active(FaultKind::kDropCommands);
    if (fresh) {
      last_counter = cmd.counter;
      last_text = cmd.text;
      last_fresh_t = t;
      if (t_first < 0) t_first = t;
      DelayedCommand& d = delayed[(delayed_head + delayed_count) % delayed.size()];
      d = {t, cmd.tau, cmd.counter};
      if (delayed_count < delayed.size()) ++delayed_count;
      else delayed_head = (delayed_head + 1) % delayed.size();
      if (mode == Mode::kWaiting) {
        mode = Mode::kRunning;
        status = "running";
        controller_was_running = true;
      }
    }
    if (mode == Mode::kRunning) {
      if (!cmd.controller_running && controller_was_running) {
        enter_waiting();  // the controller released the arm (a clean stop)
        controller_was_running = false;
        return false;
      }
      if (t - last_fresh_t > o.watchdog_s) {
        ++watchdog_trips;
        hold_latency_s.push_back(t - last_fresh_t);
        enter_hold("no fresh command for " + std::to_string(static_cast<int>(1e3 * (t - last_fresh_t))) + " ms (watchdog)");
        return false;
      }
      // The newest command at least `latency` old.
      const double latency = active_latency();
      while (delayed_count > 1 && delayed[(delayed_head + 1) % delayed.size()].t <= t - latency + 1e-9) {
        delayed_head = (delayed_head + 1) % delayed.size();
        --delayed_count;
      }
      if (delayed_count > 0 && delayed[delayed_head].t <= t - latency + 1e-9) {
        applied = delayed[delayed_head].tau;
        applied_counter = delayed[delayed_head].counter;
      }
    }
    return fresh;
  }

  // The torque the driver sends: the controller's, or its own hold; then its safety layer.
  arm::Vector7d driver_torque() const {
    const arm::JointState js = arm->joint_state();
    arm::Vector7d tau;
    if (mode == Mode::kRunning) {
      tau = applied;
    } else {
      // Hold: a joint PD to where the hold began, scaled by each joint's effort, and the last
      // command ramped down (a sudden release would drop the arm by the payload's weight).
      const double ramp = std::max(0.0, 1.0 - (t - hold_t) / o.hold_ramp_s);
      for (int i = 0; i < 7; ++i) {
        const double effort = limits_chain.limits[static_cast<std::size_t>(i)].effort > 0
                                  ? limits_chain.limits[static_cast<std::size_t>(i)].effort : 50.0;
        tau[i] = 2.0 * effort * (hold_q[i] - js.q[i]) - 0.1 * effort * js.dq[i] + ramp * hold_from[i];
      }
      // A driver whose arm does not compensate gravity holds it up itself.
      if (!arm->gravity_compensated()) tau += arm->nominal_gravity();
    }
    // Joint-limit zones (9 deg soft: damping; 6 deg hard: nothing further into the limit).
    const double soft = 9.0 * kPi / 180.0, hard = 6.0 * kPi / 180.0;
    for (int i = 0; i < 7; ++i) {
      const auto& l = limits_chain.limits[static_cast<std::size_t>(i)];
      if (l.continuous) continue;
      const double to_lower = js.q[i] - l.lower, to_upper = l.upper - js.q[i];
      const double effort = l.effort > 0 ? l.effort : 50.0;
      if (std::min(to_lower, to_upper) < soft) tau[i] -= 0.2 * effort * js.dq[i];
      if (to_lower < hard && tau[i] < 0) tau[i] = 0.0;
      if (to_upper < hard && tau[i] > 0) tau[i] = 0.0;
    }
    for (int i = 0; i < 7; ++i) {
      const double effort = limits_chain.limits[static_cast<std::size_t>(i)].effort;
      if (effort > 0) tau[i] = std::clamp(tau[i], -0.98 * effort, 0.98 * effort);
    }
    return tau;
  }

  void step() {
    arm->command(driver_torque());
    arm->wait_cycle();
    t = arm->time();
    ++cycles;
    peak_force_N = std::max(peak_force_N, arm->contact().force_on_probe.norm());
    if (live) {
      publish_arm_time_image();
    } else {
      std::lock_guard<std::mutex> lock(pose_mutex);
      probe_in_phantom = arm->probe_in_phantom();
      probe_in_base = arm->probe_in_base();
    }
    note_faults();
    if (!holds.empty() && holds.back().rest_t < 0 && arm->joint_state().dq.cwiseAbs().maxCoeff() < 0.02)
      holds.back().rest_t = t;
  }
};

ArmSimDriver::ArmSimDriver(const robot::UrdfText& urdf, const sim::SimulatedArmOptions& arm_options,
                           const ArmSimOptions& options)
    : s_(std::make_unique<State>(urdf, arm_options, options)) {
  nlohmann::json id = {{"driver", "robus arm-sim " + provenance().version},
                       {"robot", s_->limits_chain.robot_name},
                       {"joints", 7},
                       {"lockstep", options.lockstep},
                       {"compensates_gravity", arm_options.compensate_gravity}};
  s_->link.announce(id.dump());
  s_->hold_q = s_->arm->joint_state().q;
  s_->probe_in_phantom = s_->arm->probe_in_phantom();
  s_->probe_in_base = s_->arm->probe_in_base();
}

ArmSimDriver::~ArmSimDriver() {
  if (s_->igtl) s_->igtl->stop();
  if (s_->live) s_->live->stop();
}

int ArmSimDriver::igtl_port() const {
  return s_->igtl ? s_->igtl->port() : s_->live ? s_->live->port() : -1;
}

void ArmSimDriver::run(const std::atomic<bool>& stop) {
  State& s = *s_;
  std::array<double, 7> q{};
  std::array<double, 6> ft{};
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s.arm->cycle_s()));
  const auto done = [&] { return stop.load() || (s.o.duration_s > 0 && s.t >= s.o.duration_s); };
  // Real time: one round trip per tick; used in lock step too while no controller steps it.
  const auto real_time_tick = [&](Clock::time_point& next, Clock::time_point& last) {
    std::this_thread::sleep_until(next);
    const Clock::time_point start = Clock::now();
    if (s.timing.cycles++ > 0) s.timing.period.add(seconds(start - last));
    last = start;
    s.link.exchange(s.sensors(q, ft), s.cmd);
    s.timing.round_trip.add(seconds(Clock::now() - start));
    s.take_command();
    s.step();
    next += period;
    // After an overrun the arm's time goes on, as a real arm's does: the missed ticks are stepped
    // at once with the torque in force (the controller could not have changed it: nothing was
    // exchanged), so the arm's clock keeps with the wall clock.
    const Clock::time_point now = Clock::now();
    if (now > next) {
      ++s.overruns;
      int missed = static_cast<int>((now - next) / period);
      for (int k = 0; k < std::min(missed, 200); ++k) s.step();
      next += missed * period;
    }
  };
  if (!s.o.lockstep) {
    Clock::time_point next = Clock::now(), last = next;
    while (!done()) real_time_tick(next, last);
    return;
  }
  // Lock step: publish the initial state, then one step per request. While no controller has
  // come (or after one released the arm) the physics waits with it; a controller that vanishes
  // mid-run (no step request for lockstep_wait_s) trips the watchdog, and the arm is then held
  // in real time until a controller steps it again.
  s.link.exchange(s.sensors(q, ft), s.cmd);
  s.take_command();
  // Waits for a step request in slices of 0.1 s, so that a signal ends arm-sim at once.
  const auto wait_step = [&](long long& counter) {
    const Clock::time_point until =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s.o.lockstep_wait_s));
    while (!done()) {
      const double left = seconds(until - Clock::now());
      if (left <= 0.0) return false;
      if (s.link.wait_step(std::min(0.1, left), counter)) return true;
    }
    return false;
  };
  while (!done()) {
    long long counter = 0;
    if (wait_step(counter)) {
      s.link.read_command(s.cmd);
      s.take_command();
      s.step();
      ++s.timing.cycles;
      s.link.publish_and_release(s.sensors(q, ft), counter);
      continue;
    }
    if (done()) break;
    s.link.read_command(s.cmd);
    // A clean release (is_running 0) -> waiting, not a trip; nor is a command that came with
    // its step request still on the way.
    const bool fresh = s.take_command();
    s.note_faults();
    if (s.mode == Mode::kRunning && !fresh) {
      ++s.watchdog_trips;
      s.hold_latency_s.push_back(s.t - s.last_fresh_t);
      s.enter_hold("no step request for " + std::to_string(s.o.lockstep_wait_s) + " s (lock-step watchdog)");
    }
    if (s.mode != Mode::kHold) continue;
    Clock::time_point next = Clock::now(), last = next;
    while (!done() && !s.link.poll_step(counter)) real_time_tick(next, last);
    if (done()) break;
    s.link.read_command(s.cmd);
    s.take_command();
    s.step();
    s.link.publish_and_release(s.sensors(q, ft), counter);
  }
  // A release that came after the last step (is_running 0) is seen before the summary.
  s.link.read_command(s.cmd);
  s.take_command();
  s.note_faults();
}

nlohmann::json ArmSimDriver::summary_json() const {
  const State& s = *s_;
  nlohmann::json faults = nlohmann::json::array();
  for (const FaultRecord& f : s.faults) {
    nlohmann::json j = {{"kind", to_string(f.fault.kind)}, {"at_s", f.fault.at_s}, {"injected", f.injected}};
    if (f.fault.kind == FaultKind::kLatency) j["latency_ms"] = 1e3 * f.fault.latency_s;
    if (f.injected) {
      j["injected_at_s"] = f.injected_t;
      j["fault_to_release_ms"] = f.released_t >= 0 ? nlohmann::json(1e3 * (f.released_t - f.injected_t)) : nlohmann::json();
      j["fault_to_rest_ms"] = f.rest_t >= 0 ? nlohmann::json(1e3 * (f.rest_t - f.injected_t)) : nlohmann::json();
      j["peak_force_after_fault_N"] = f.peak_force_after_N;
    }
    faults.push_back(j);
  }
  nlohmann::json holds = nlohmann::json::array();
  for (const auto& h : s.holds)
    holds.push_back({{"t_s", h.t}, {"reason", h.reason},
                     {"to_rest_ms", h.rest_t >= 0 ? nlohmann::json(1e3 * (h.rest_t - h.t)) : nlohmann::json()}});
  double worst_hold = 0.0;
  for (double h : s.hold_latency_s) worst_hold = std::max(worst_hold, h);
  return {{"format", "robus-arm-sim-summary"},
          {"format_version", "1.0"},
          {"transport", s.o.endpoint.describe()},
          {"lockstep", s.o.lockstep},
          {"robot", s.limits_chain.robot_name},
          {"cycles", s.cycles},
          {"arm_time_s", s.t},
          {"first_command_s", s.t_first},
          {"controller_sessions", s.sessions},
          {"peak_force_N", s.peak_force_N},
          {"final_contact_force_N", s.arm->contact().force_on_probe.norm()},
          {"watchdog_s", s.o.watchdog_s},
          {"watchdog_trips", s.watchdog_trips},
          {"hold_latency_ms", s.hold_latency_s.empty() ? nlohmann::json() : nlohmann::json(1e3 * worst_hold)},
          {"holds", holds},
          {"final_status", s.status},
          {"malformed_commands", s.malformed},
          {"overruns", s.overruns},
          {"images_sent", s.igtl ? s.igtl->images_sent() : s.live ? s.live->counters().images_sent.load() : 0},
          {"faults", faults},
          {"timing", s.timing.to_json(s.arm->cycle_s())}};
}

}  // namespace robus::bench
