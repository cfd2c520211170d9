#include "sai/redis_arm.h"

#include <unistd.h>

#include <cmath>
#include <stdexcept>
#include <thread>

#include "core/errors.h"
#include "core/log.h"
#include "sai/realtime.h"
#include "sai/redis_value.h"

namespace robus::sai {
namespace {

using Clock = std::chrono::steady_clock;

// The MGET of every cycle, in this order.
enum SensorKey { kQ, kDq, kTau, kForce, kMoment, kStateCounter, kAppliedCounter, kDriverStatus, kSensorKeys };

std::chrono::microseconds micros(double s) { return std::chrono::microseconds(static_cast<long long>(s * 1e6)); }

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// The vector of `key` (n values) into out; NaN on kNonFinite; TransportError when malformed.
ValueStatus read_vector(const ReplyView& v, const std::string& key, double* out, int n) {
  if (v.type == ReplyView::Type::kNil) return ValueStatus::kMalformed;
  if (v.type != ReplyView::Type::kString) throw TransportError(key + ": not a string value");
  const ValueStatus s = parse_vector(v.data, v.size, out, n);
  if (s == ValueStatus::kMalformed)
    throw TransportError(key + ": not an array of " + std::to_string(n) + " numbers: '" +
                         v.text().substr(0, 80) + "'");
  return s;
}

bool read_counter(const ReplyView& v, long long& out) {
  return v.type == ReplyView::Type::kString && parse_counter(v.data, v.size, out);
}

}  // namespace

std::string controller_client_name(const std::string& prefix) { return "robus-controller@" + prefix; }

RedisArm::RedisArm(const RedisArmOptions& options)
    : o_(options),
      keys_([&] {
        KeyNames k = options.keys;
        k.prefix = options.endpoint.prefix;
        return make_sai_keys(k);
      }()),
      link_(options.endpoint, micros(options.lockstep ? options.lockstep_timeout_s + 1.0 : options.io_timeout_s),
            options.client_name.empty() ? controller_client_name(options.endpoint.prefix) : options.client_name) {
  if (!(o_.cycle_s > 0.0) || !(o_.deadline_s > 0.0) || o_.max_missed_in_row < 1)
    throw std::invalid_argument("RedisArm: cycle, deadline and missed budget must be positive");
  tau_text_.reserve(256);
  counter_text_.reserve(32);
  last_state_text_.reserve(1024);
  last_ft_text_.reserve(256);
  // Who is there: the driver's identity (robus drivers) and a first state.
  link_.append({"GET", keys_.driver_identity});
  queue_sensor_read();
  link_.round_trip();
  const ReplyView id = link_.reply(0);
  if (link_.element(1, kQ).type == ReplyView::Type::kNil)
    throw TransportError(o_.endpoint.describe() + ": no joint state at " + keys_.joint_positions +
                         " (is the driver running, with robot name '" + o_.keys.robot + "'?)");
  if (id.type == ReplyView::Type::kString) {
    driver_identity_ = id.text();
    const auto j = nlohmann::json::parse(driver_identity_, nullptr, false);
    if (j.is_object()) {
      const int joints = j.value("joints", 7);
      const std::string robot = j.value("robot", std::string());
      if (joints != 7)
        throw std::invalid_argument("the driver at " + o_.endpoint.describe() + " drives " + std::to_string(joints) +
                                    " joints; the controller needs 7");
      if (j.contains("compensates_gravity") && j["compensates_gravity"].is_boolean() &&
          j["compensates_gravity"].get<bool>() != o_.gravity_compensated)
        throw std::invalid_argument(
            "the driver at " + o_.endpoint.describe() +
            (o_.gravity_compensated ? " does not compensate gravity: give --no-driver-gravity"
                                    : " compensates gravity itself: leave out --no-driver-gravity"));
      if (!o_.expected_robot.empty() && !robot.empty() && robot != o_.expected_robot)
        throw std::invalid_argument("the driver at " + o_.endpoint.describe() + " drives robot '" + robot +
                                    "', but the controller's model is '" + o_.expected_robot +
                                    "' (give the same URDF to both, --robot)");
    }
  }
  epoch_ = Clock::now();
  read_sensors(1, 0.0);
  if (!wrench_.valid)
    throw TransportError(o_.endpoint.describe() + ": no F/T reading at " + keys_.ft_force + " / ::moment (is the F/T "
                         "driver running, with link name '" + o_.keys.ft_link + "'?)");
  wrench_.t = 0.0;
  state_.t = 0.0;
  last_fresh_state_t_ = 0.0;
  next_tick_ = epoch_;
}

arm::ArmInfo RedisArm::info() const {
  std::string driver = "SAI driver";
  std::string robot = o_.keys.robot;
  const auto j = nlohmann::json::parse(driver_identity_, nullptr, false);
  if (j.is_object()) {
    driver = j.value("driver", driver);
    robot = j.value("robot", robot);
  }
  return {o_.endpoint.describe() + (o_.lockstep ? " (lock step)" : ""), robot, driver, 7, o_.lockstep};
}

void RedisArm::start() {
  if (started_) return;
  if (link_broken_) throw TransportError(o_.endpoint.describe() + ": the connection was lost");
  started_ = true;
  if (!o_.lockstep && o_.rt_priority > 0 && !priority_set_) {
    priority_set_ = true;
    const std::string why = use_realtime_priority(o_.rt_priority);
    if (!why.empty())
      log::warn("no real-time priority for the control loop (", why, "): deadlines may be missed on a loaded machine");
  }
  char session[64];
  std::snprintf(session, sizeof session, "%d-%lld", static_cast<int>(::getpid()),
                static_cast<long long>(Clock::now().time_since_epoch().count()));
  session_ = session;

  // No stale go/done entries of an earlier run may drive the lock step.
  if (o_.lockstep) link_.append({"DEL", keys_.lockstep_done});
  link_.append({"SET", keys_.controller_session, session_});
  link_.append({"SET", keys_.controller_running, "1"});
  link_.round_trip();
  next_tick_ = Clock::now();
}

void RedisArm::stop() noexcept {
  if (!started_) return;
  started_ = false;
  try {
    // Seven zeros, as OpenSai's controller leaves the key on a clean exit, and the flag down.
    const double zeros[7] = {0, 0, 0, 0, 0, 0, 0};
    format_vector(zeros, 7, tau_text_);
    link_.set_timeout(micros(0.2));
    link_.append({"SET", keys_.control_torques, tau_text_});
    link_.append({"SET", keys_.controller_running, "0"});
    link_.round_trip();
  } catch (const std::exception& e) {
    log::warn("could not release the arm at ", o_.endpoint.describe(), ": ", e.what(),
              " (the driver's watchdog must hold it)");
  }
}

void RedisArm::command(const arm::Vector7d& tau) {
  if (!tau.allFinite()) throw SafetyStop("a non-finite joint torque command was refused");
  tau_ = tau;
}

double RedisArm::clock_now() const {
  if (o_.lockstep) return lockstep_t_.load();
  return seconds(Clock::now() - epoch_);
}

void RedisArm::queue_command() {
  format_vector(tau_.data(), 7, tau_text_);
  counter_text_ = std::to_string(++command_counter_);
  const char* argv[5] = {"MSET", keys_.control_torques.c_str(), tau_text_.c_str(), keys_.command_counter.c_str(),
                         counter_text_.c_str()};
  const std::size_t len[5] = {4, keys_.control_torques.size(), tau_text_.size(), keys_.command_counter.size(),
                              counter_text_.size()};
  link_.append(5, argv, len);
}

void RedisArm::queue_sensor_read() {
  const char* argv[kSensorKeys + 1] = {"MGET",
                                       keys_.joint_positions.c_str(),
                                       keys_.joint_velocities.c_str(),
                                       keys_.joint_torques.c_str(),
                                       keys_.ft_force.c_str(),
                                       keys_.ft_moment.c_str(),
                                       keys_.state_counter.c_str(),
                                       keys_.applied_command_counter.c_str(),
                                       keys_.driver_status.c_str()};
  std::size_t len[kSensorKeys + 1];
  for (int i = 0; i <= kSensorKeys; ++i) len[i] = std::char_traits<char>::length(argv[i]);
  link_.append(kSensorKeys + 1, argv, len);
}

void RedisArm::read_sensors(std::size_t r, double t) {
  if (link_.reply(r).type != ReplyView::Type::kArray || link_.reply(r).size != kSensorKeys)
    throw TransportError(o_.endpoint.describe() + ": unexpected reply to the sensor read");
  // Joint state.
  arm::JointState js = state_;
  const ValueStatus sq = read_vector(link_.element(r, kQ), keys_.joint_positions, js.q.data(), 7);
  const ValueStatus sdq = read_vector(link_.element(r, kDq), keys_.joint_velocities, js.dq.data(), 7);
  if (sq == ValueStatus::kMalformed || sdq == ValueStatus::kMalformed)
    throw TransportError(o_.endpoint.describe() + ": the joint state keys " + keys_.joint_positions +
                         " / joint_velocities are gone (the driver stopped?)");
  // Measured torques are optional (the KUKA driver publishes none).
  const ReplyView tau_v = link_.element(r, kTau);
  if (tau_v.type != ReplyView::Type::kNil) read_vector(tau_v, keys_.joint_torques, js.tau.data(), 7);
  long long counter = -1;
  const bool has_counter = read_counter(link_.element(r, kStateCounter), counter);
  bool fresh;
  if (has_counter) {
    has_counters_ = true;
    fresh = counter != state_counter_;
    state_counter_ = counter;
  } else {
    // No counter (a SAI driver): fresh when the text changed.
    const ReplyView q = link_.element(r, kQ), dq = link_.element(r, kDq);
    const std::size_t n = q.size + dq.size + tau_v.size;
    fresh = n != last_state_text_.size() ||
            last_state_text_.compare(0, q.size, q.data, q.size) != 0 ||
            last_state_text_.compare(q.size, dq.size, dq.data, dq.size) != 0 ||
            (tau_v.size && last_state_text_.compare(q.size + dq.size, tau_v.size, tau_v.data, tau_v.size) != 0);
    if (fresh) {
      last_state_text_.assign(q.data, q.size);
      last_state_text_.append(dq.data, dq.size);
      if (tau_v.size) last_state_text_.append(tau_v.data, tau_v.size);
    }
  }
  const double previous_t = state_.t;
  state_ = js;
  if (fresh || t - last_fresh_state_t_ <= o_.stale_tolerance_s) {
    state_.t = t;
    if (fresh) last_fresh_state_t_ = t;
    else ++stale_reads_;
  } else {
    state_.t = previous_t;  // the runner's stale check stops on a time that does not advance
  }
  // F/T.
  const ReplyView f = link_.element(r, kForce), m = link_.element(r, kMoment);
  if (f.type == ReplyView::Type::kNil || m.type == ReplyView::Type::kNil) {
    wrench_.valid = false;
  } else {
    arm::ForceTorque w = wrench_;
    read_vector(f, keys_.ft_force, w.force.data(), 3);
    read_vector(m, keys_.ft_moment, w.torque.data(), 3);
    w.valid = true;
    const std::size_t n = f.size + m.size;
    const bool changed = n != last_ft_text_.size() || last_ft_text_.compare(0, f.size, f.data, f.size) != 0 ||
                         last_ft_text_.compare(f.size, m.size, m.data, m.size) != 0;
    if (changed) {
      last_ft_text_.assign(f.data, f.size);
      last_ft_text_.append(m.data, m.size);
      w.t = t;
      last_fresh_ft_t_ = t;
    } else {
      ++repeated_ft_;
      if (t - last_fresh_ft_t_ <= o_.stale_tolerance_s) w.t = t;  // else its time stays: stale
    }
    wrench_ = w;
  }
  // The driver's side of things (robus drivers).
  long long applied = -1;
  if (read_counter(link_.element(r, kAppliedCounter), applied)) applied_counter_ = applied;
  const ReplyView status = link_.element(r, kDriverStatus);
  if (status.type == ReplyView::Type::kString) driver_status_.assign(status.data, status.size);
}

void RedisArm::check_driver(double t) {
  // "hold:SESSION:REASON": the driver holds the arm on its own; a hold of an earlier controller's
  // session is cleared by the driver when it sees this one's.
  if (driver_status_.rfind("hold:", 0) == 0) {
    const std::size_t colon = driver_status_.find(':', 5);
    const std::string session = driver_status_.substr(5, colon == std::string::npos ? std::string::npos : colon - 5);
    if (session == session_) {
      health_ = {false, "the driver holds the arm: " + driver_status_.substr(colon == std::string::npos ? 5 : colon + 1)};
      throw SafetyStop(health_.detail);
    }
  }
  if (applied_counter_ >= 0 && started_) {
    const double latency = static_cast<double>(command_counter_ - applied_counter_) * o_.cycle_s;
    worst_latency_s_ = std::max(worst_latency_s_, latency);
    if (latency > o_.max_command_latency_s && t > 0.1) {
      health_ = {false, "the driver applies the commands " + std::to_string(1e3 * latency) + " ms late (budget " +
                            std::to_string(1e3 * o_.max_command_latency_s) + " ms)"};
      throw SafetyStop(health_.detail);
    }
  }
}

void RedisArm::record_timing(Clock::time_point tick, Clock::time_point done) {
  ++timing_.cycles;
  if (timing_.cycles > 1) timing_.period.add(seconds(tick - last_start_));
  last_start_ = tick;
  timing_.round_trip.add(seconds(done - tick));
  if (seconds(done - tick) > o_.deadline_s) {
    ++timing_.missed;
    ++timing_.missed_in_row;
    timing_.worst_missed_in_row = std::max(timing_.worst_missed_in_row, timing_.missed_in_row);
  } else {
    timing_.missed_in_row = 0;
  }
}

void RedisArm::wait_cycle() {
  if (!started_) start();
  try {
    exchange();
  } catch (const TransportError&) {
    link_broken_ = true;
    throw;
  }
}

void RedisArm::exchange() {
  if (o_.lockstep) {
    queue_command();
    const char* push[3] = {"RPUSH", keys_.lockstep_go.c_str(), counter_text_.c_str()};
    const std::size_t push_len[3] = {5, keys_.lockstep_go.size(), counter_text_.size()};
    link_.append(3, push, push_len);
    char timeout[32];
    std::snprintf(timeout, sizeof timeout, "%.3f", o_.lockstep_timeout_s);
    const char* pop[3] = {"BLPOP", keys_.lockstep_done.c_str(), timeout};
    const std::size_t pop_len[3] = {5, keys_.lockstep_done.size(), std::char_traits<char>::length(timeout)};
    link_.append(3, pop, pop_len);
    queue_sensor_read();
    const Clock::time_point t0 = Clock::now();
    link_.round_trip();
    // Lock step has no deadline: only the round trip's duration is kept.
    timing_.round_trip.add(seconds(Clock::now() - t0));
    if (timing_.cycles++ > 0) timing_.period.add(seconds(t0 - last_start_));
    last_start_ = t0;
    if (link_.reply(2).type != ReplyView::Type::kArray)
      throw TransportError("the driver at " + o_.endpoint.describe() + " did not step within " +
                           std::to_string(o_.lockstep_timeout_s) + " s (lock step)");
    const double t = static_cast<double>(++lockstep_cycles_) * o_.cycle_s;  // no running sum: no drift
    lockstep_t_.store(t);
    read_sensors(3, t);
    check_driver(t);
    return;
  }
  if (!clock_started_) {
    // The controller's clock starts with its first command, as arm-sim's fault times do.
    clock_started_ = true;
    epoch_ = next_tick_ = Clock::now();
    state_.t = wrench_.t = last_fresh_state_t_ = last_fresh_ft_t_ = 0.0;
  }
  Clock::time_point now = Clock::now();
  if (now < next_tick_) {
    std::this_thread::sleep_until(next_tick_);
    now = Clock::now();
  }
  const Clock::time_point tick = next_tick_ <= now ? next_tick_ : now;
  queue_command();
  queue_sensor_read();
  link_.round_trip();
  const Clock::time_point done = Clock::now();
  record_timing(tick, done);
  if (timing_.missed_in_row > o_.max_missed_in_row) {
    health_ = {false, std::to_string(timing_.missed_in_row) + " cycles in a row missed their " +
                          std::to_string(1e3 * o_.deadline_s) + " ms deadline"};
    throw SafetyStop(health_.detail);
  }
  // The next tick; after an overrun the missed ticks are skipped, not caught up in a burst.
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.cycle_s));
  next_tick_ += period;
  while (next_tick_ <= done) {
    next_tick_ += period;
    ++timing_.skipped;
  }
  const double t = seconds(done - epoch_);
  read_sensors(1, t);
  check_driver(t);
}

nlohmann::json RedisArm::summary_json() const {
  nlohmann::json j = {{"transport", o_.endpoint.describe()},
                      {"lockstep", o_.lockstep},
                      {"robot_name", o_.keys.robot},
                      {"keys", {{"joint_positions", keys_.joint_positions},
                                {"control_torques", keys_.control_torques},
                                {"ft_force", keys_.ft_force}}},
                      {"driver_counters", has_counters_},
                      {"commands", command_counter_},
                      {"stale_state_reads", stale_reads_},
                      {"repeated_ft_reads", repeated_ft_},
                      {"timing", timing_.to_json(o_.deadline_s)}};
  if (applied_counter_ >= 0) j["worst_command_latency_ms"] = 1e3 * worst_latency_s_;
  const auto id = nlohmann::json::parse(driver_identity_, nullptr, false);
  if (id.is_object()) j["driver"] = id;
  return j;
}

}  // namespace robus::sai
