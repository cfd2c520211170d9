#pragma once
// arm-sim: the simulated bench (the MuJoCo plant on the digital phantom, the wrist F/T, the
// B-mode probe) as a driver process behind the SAI Redis keys, as a Franka behind the SAI driver
// would be. It serves the keys of sai/sai_keys.h at 1 kHz in real time, or one physics step per
// command in lock step (tests: faster than real time, the same every run), and publishes the
// probe's B-mode frames over OpenIGTLink (IMAGE, timestamped, as a PLUS server does).
//
// Driver-side safety, as SAI's Franka driver does (docs/sai-redis.md, 3.3): torques saturated
// at 98 % of the URDF effort, joint-limit zones (9 deg: damping; 6 deg: no torque further into
// the limit). And what the SAI driver does not have (robus's own, docs/arm-sim.md): a command
// watchdog — no fresh command within watchdog_s -> hold the position and ramp the last command
// down — and a status key that tells the controller so.
//
// Faults for the tests of the controller's safety stops (`--inject KIND@T`, T in seconds of arm
// time after the first command): ft-dropout (the F/T keys stop being written), ft-nan, ft-freeze
// (the same F/T value from T on), state-nan, latency:MS (commands applied MS later),
// drop-commands (commands ignored: the watchdog trips), image-loss (no more frames),
// disconnect (the controller's Redis connection is closed).
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "robot/serial_chain.h"
#include "sai/redis_link.h"
#include "sai/sai_keys.h"
#include "sim/simulated_arm.h"

namespace robus::bench {

enum class FaultKind { kFtDropout, kFtNan, kFtFreeze, kStateNan, kLatency, kDropCommands, kImageLoss, kDisconnect };
const char* to_string(FaultKind kind);

struct Fault {
  FaultKind kind = FaultKind::kFtDropout;
  double at_s = 0.0;       // arm time after the first command
  double latency_s = 0.0;  // kLatency
};
// "KIND@T" or "latency:MS@T". UsageError naming the option when malformed.
Fault parse_fault(const std::string& spec);

struct ArmSimOptions {
  sai::RedisEndpoint endpoint;
  sai::KeyNames keys;
  bool lockstep = false;
  double watchdog_s = 0.010;       // no fresh command for this long: hold
  double hold_ramp_s = 0.100;      // the last command ramps to zero over this while holding
  double lockstep_wait_s = 2.0;    // lock step: no step request for this long (wall): hold in real time
  double duration_s = 0.0;         // > 0: end after this much arm time
  std::vector<Fault> faults;
  int igtl_port = -1;              // -1: no images; 0: any free port
  std::string image_name = "Image_Reference";
  std::string pose_name = "ProbeToReference";
};

class ArmSimDriver {
 public:
  // Connects to Redis (sai::TransportError when it cannot) and builds the bench.
  ArmSimDriver(const robot::UrdfText& urdf, const sim::SimulatedArmOptions& arm_options,
               const ArmSimOptions& options);
  ~ArmSimDriver();
  ArmSimDriver(const ArmSimDriver&) = delete;
  ArmSimDriver& operator=(const ArmSimDriver&) = delete;

  // The OpenIGTLink port the frames are served on (-1: none).
  int igtl_port() const;
  // Serves until `stop` is set (a signal), options.duration_s of arm time, or a Redis failure
  // (sai::TransportError; the arm was holding when it happened).
  void run(const std::atomic<bool>& stop);
  nlohmann::json summary_json() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace robus::bench
