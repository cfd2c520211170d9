#pragma once
// The driver's side of the SAI keys (sai/sai_keys.h), as arm-sim serves them: publish the joint
// state and the F/T, read the command. Real time: one pipelined round trip per tick (MSET of the
// sensor keys, MGET of the command keys). Lock step: wait for the controller's counter on the
// step list, read the command, step, publish, push the counter back.
#include <chrono>
#include <string>

#include "arm/arm_interface.h"
#include "sai/redis_link.h"
#include "sai/sai_keys.h"

namespace robus::sai {

// What the driver publishes in one cycle. Pointers to 7 (joints) or 3 (F/T) values; the values
// are printed as they are (a NaN prints "nan", as a C++ stream would).
struct DriverSensors {
  const double* q = nullptr;
  const double* dq = nullptr;
  const double* tau = nullptr;
  const double* force = nullptr;   // null: the F/T keys are not written this cycle
  const double* moment = nullptr;
  long long state_counter = 0;
  long long applied_command_counter = -1;  // -1: not written
  const std::string* status = nullptr;     // null: not written
};

struct DriverCommand {
  bool present = false;        // the command key exists and holds 7 finite numbers
  bool malformed = false;      // it exists but does not
  arm::Vector7d tau = arm::Vector7d::Zero();
  long long counter = -1;      // robus's command counter (-1: none)
  std::string text;            // the raw value (for controllers without a counter)
  std::string session;         // robus's controller session token ("" none)
  bool controller_running = false;  // OpenSai's is_running == 1
};

class DriverLink {
 public:
  DriverLink(const RedisEndpoint& endpoint, const KeyNames& names, std::chrono::microseconds timeout);
  const SaiKeys& keys() const { return keys_; }
  RedisLink& link() { return link_; }

  // Before the first cycle: the driver's identity, status "waiting", no stale lock-step entries,
  // and no command of an earlier run (zeros, as the SAI driver checks at startup).
  void announce(const std::string& identity_json);
  // Real time: publish and read in one round trip.
  void exchange(const DriverSensors& sensors, DriverCommand& command);
  // Lock step: the controller's next counter, or false after `timeout_s` without one.
  bool wait_step(double timeout_s, long long& counter);
  // Lock step: without waiting, a step request if one is queued.
  bool poll_step(long long& counter);
  void read_command(DriverCommand& command);
  // Lock step: publish and hand the step back.
  void publish_and_release(const DriverSensors& sensors, long long counter);
  // The controller's connection(s) by client name (CLIENT LIST / CLIENT KILL ID): how arm-sim
  // injects a lost connection. Returns how many were closed.
  int kill_clients(const std::string& client_name);

 private:
  void queue_publish(const DriverSensors& sensors);
  void queue_command_read();
  void parse_command(std::size_t reply, DriverCommand& command);
  SaiKeys keys_;
  RedisLink link_;
  std::string q_text_, dq_text_, tau_text_, force_text_, moment_text_, counter_text_, applied_text_;
};

}  // namespace robus::sai
