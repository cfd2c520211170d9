#pragma once
// `--arm redis://HOST[:PORT][/PREFIX]`: an arm behind a SAI/OpenSai Redis driver (the Franka or
// KUKA driver, or robus's arm-sim), driven through the keys of sai/sai_keys.h.
//
// One cycle (wait_cycle): sleep to the cycle's tick, then one pipelined round trip — write the
// command computed since the last tick (MSET of control_torques and robus's command counter) and
// read every sensor key (one MGET) — and return with a fresh state for the controller. In
// lock-step mode (arm-sim --lockstep) there is no tick: the round trip also pushes the counter
// to the driver's step list and blocks until the driver has stepped (BLPOP), so a run is
// deterministic and as fast as the two processes can go.
//
// Clock: the controller's own (the steady clock since the first command; in lock step, cycles x
// 1 ms). SAI publishes no timestamp; a state is fresh when robus's state counter advanced, or,
// from a driver without it, when its text changed; an F/T reading when its value changed (a
// real sensor's noise changes it every sample). A repeated state or reading is still reported
// as current for stale_tolerance_s (the two 1 kHz loops are not synchronised, and a shared
// machine stalls either for a few ms now and then); after that its time stops advancing and the
// runner's stale-sensor check (safety.stale_sensor_s) stops the scan. The tolerance is the
// deadline budget's: 20 ms, what libfranka allows (20 lost packets).
//
// It stops the scan (throws) on: a lost connection, a timeout or an error reply (TransportError);
// a malformed value (TransportError: a protocol error); deadlines missed more than
// max_missed_in_row cycles in a row; the driver reporting that it holds the arm, or applying
// commands later than max_command_latency_s (SafetyStop). Non-finite values are passed on as
// NaN: the runner's sensor check stops on them (kNonFiniteSensor).
#include <atomic>
#include <chrono>
#include <string>

#include <nlohmann/json.hpp>

#include "arm/arm_interface.h"
#include "sai/cycle_timing.h"
#include "sai/redis_link.h"
#include "sai/sai_keys.h"

namespace robus::sai {

struct RedisArmOptions {
  RedisEndpoint endpoint;
  KeyNames keys;                          // keys.prefix is taken from the endpoint
  bool lockstep = false;
  double cycle_s = 0.001;
  double deadline_s = 0.001;              // a round trip done later than this after its tick is missed
  int max_missed_in_row = 20;             // libfranka's budget: 20 late packets in a row stop the robot
  double stale_tolerance_s = 0.020;
  double max_command_latency_s = 0.020;   // from the driver's applied counter (robus drivers only)
  double io_timeout_s = 0.100;            // real time: one round trip
  double lockstep_timeout_s = 5.0;        // lock step: the driver's step
  bool gravity_compensated = true;        // the Franka and the KUKA compensate gravity themselves
  std::string expected_robot;             // the controller's robot name; checked against arm-sim's identity
  std::string client_name;                // "": controller_client_name(prefix)
  int rt_priority = 0;                    // real time: SCHED_FIFO priority of the control thread (sai/realtime.h)
};

// The controller's Redis client name (CLIENT SETNAME): "robus-controller@PREFIX", so that a
// driver, or a person with redis-cli, can tell it apart from other prefixes' controllers on the
// same server.
std::string controller_client_name(const std::string& prefix);

class RedisArm : public arm::Arm {
 public:
  // start() begins a controller session (a new token, so a hold of an earlier session is not
  // this one's), stop() ends it; a scan runner does both around every run.
  // Connects and reads the first state. Throws TransportError when the server or the driver is
  // not there (no joint state), InputError-like std::invalid_argument when the driver's robot
  // (identity, joint count) is not the controller's.
  explicit RedisArm(const RedisArmOptions& options);

  arm::ArmInfo info() const override;
  arm::ArmHealth health() const override { return health_; }
  void start() override;
  void stop() noexcept override;
  double cycle_s() const override { return o_.cycle_s; }
  arm::JointState joint_state() const override { return state_; }
  arm::ForceTorque wrench() const override { return wrench_; }
  void command(const arm::Vector7d& tau) override;
  bool gravity_compensated() const override { return o_.gravity_compensated; }
  void wait_cycle() override;

  // The controller's clock now (s): what an image source stamps its frames with. Thread-safe.
  double clock_now() const;
  const CycleTiming& timing() const { return timing_; }
  const SaiKeys& keys() const { return keys_; }
  // Timing, counters and the driver's identity, for the scan summary.
  nlohmann::json summary_json() const;

 private:
  void exchange();  // one cycle's round trip
  void queue_command();
  void queue_sensor_read();
  void read_sensors(std::size_t reply_index, double t);
  void check_driver(double t);
  void record_timing(std::chrono::steady_clock::time_point tick, std::chrono::steady_clock::time_point done);

  RedisArmOptions o_;
  SaiKeys keys_;
  RedisLink link_;
  std::chrono::steady_clock::time_point epoch_, next_tick_, last_start_;
  bool started_ = false, has_counters_ = false, link_broken_ = false, priority_set_ = false, clock_started_ = false;
  long long command_counter_ = 0, state_counter_ = -1, applied_counter_ = -1;
  arm::Vector7d tau_ = arm::Vector7d::Zero();
  std::string tau_text_, counter_text_, last_state_text_, last_ft_text_;
  arm::JointState state_;
  arm::ForceTorque wrench_;
  double last_fresh_state_t_ = 0.0, last_fresh_ft_t_ = 0.0;
  std::atomic<double> lockstep_t_{0.0};
  long long lockstep_cycles_ = 0;  // read by an image source's receive thread
  std::string driver_identity_, driver_status_, session_;
  arm::ArmHealth health_;
  CycleTiming timing_;
  std::uint64_t stale_reads_ = 0, repeated_ft_ = 0;
  double worst_latency_s_ = 0.0;
};

}  // namespace robus::sai
