#pragma once
// The arm a tool names with --arm, opened the same way for execute-scan and probe-ribs:
//   sim                                   the simulated bench in this process (the default);
//   redis://HOST[:PORT][/PREFIX]          a SAI/OpenSai driver over Redis (a Franka, a KUKA, or
//                                         robus's arm-sim), sai/redis_arm.h.
// and where the ultrasound frames come from (--images): the simulated probe for `sim`, none
// for a Redis arm unless --images igtl://HOST[:PORT] names a PLUS server or any OpenIGTLink
// sender (arm-sim --igtl-port serves its probe's). Frames over OpenIGTLink are stamped on the
// arm's clock when they arrive and placed on the probe with the simulated probe's calibration
// (image_to_probe of the scan configuration; without it the simulated probe's,
// sim::probe_image_calibration, which is right for arm-sim).
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "arm/arm_interface.h"
#include "arm/image_source.h"
#include "bench/simulated_bench.h"
#include "core/command.h"
#include "robot/serial_chain.h"
#include "sai/redis_arm.h"
#include "scan/scan_config.h"

namespace robus::bench {

struct ArmSpec {
  std::string arm = "sim";
  std::string robot_name = "FrankaRobot";   // SAI robotName
  std::string ft_link = "end-effector";     // the F/T driver's linkName
  std::string password_file;                // else ROBUS_REDIS_PASSWORD / REDISCLI_AUTH
  bool lockstep = false;                    // with arm-sim --lockstep
  bool driver_compensates_gravity = true;
  double deadline_ms = 1.0;
  int max_missed_in_row = 20;
  int rt_priority = 20;                     // real time: SCHED_FIFO of the control thread (0: none)
  std::string images;                       // "" default, "none", igtl://HOST[:PORT]
  std::string image_name;                   // IMAGE device name ("" any)
  double image_rate_hz = 0.0;               // announced rate (0: the simulated probe's)
  std::string image_size;                   // announced "WxH" ("": the simulated probe's)
  bool simulated() const { return arm == "sim"; }
};

// The options of ArmSpec on a tool's command line (the same names in every tool).
void add_arm_options(Command& cmd, ArmSpec& spec);

// Checks the spec's syntax before anything is read (UsageError: exit 2).
void check_arm_spec(const ArmSpec& spec);

class OpenedArm {
 public:
  virtual ~OpenedArm() = default;
  virtual arm::Arm& arm() = 0;
  // Where the frames come from (null: none).
  const arm::ImageSource* images() const { return images_; }
  // The simulated bench's arm (ground truth for tests), or null.
  virtual sim::SimulatedArm* simulated_arm() { return nullptr; }
  // Transport figures for the scan summary (timing, counters, the driver), or null.
  virtual nlohmann::json summary_json() const { return nullptr; }

 protected:
  const arm::ImageSource* images_ = nullptr;
  std::unique_ptr<arm::ImageSource> owned_images_;
  friend std::unique_ptr<OpenedArm> open_arm(const ArmSpec&, const robot::UrdfText&, const scan::ScanConfig&,
                                             const sim::SimulatedArmOptions&);
};

// `urdf` and `config` are the controller's; `sim_options` the bench's arm (used for `sim`
// only). Redis: connects and checks the driver's robot against the URDF's; throws UsageError
// for a malformed spec, RuntimeFailure when the driver cannot be reached.
std::unique_ptr<OpenedArm> open_arm(const ArmSpec& spec, const robot::UrdfText& urdf, const scan::ScanConfig& config,
                                    const sim::SimulatedArmOptions& sim_options);

}  // namespace robus::bench
