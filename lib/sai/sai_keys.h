#pragma once
// The Redis keys of the SAI/OpenSai drivers (docs/sai-redis.md gives each key's source), and the
// few keys robus adds beside them for what SAI has no key for: a state counter, the command
// counter the driver has applied (so that the controller measures its latency), the driver's
// status (so that a driver that holds the arm stops the controller), and the lock-step handshake
// of arm-sim. A real SAI driver writes none of the robus keys; the controller then falls back to
// what SAI offers (docs/sai-redis.md, "robus extensions").
#include <string>

namespace robus::sai {

struct KeyNames {
  std::string prefix = "sai";             // "" gives keys that start with "sensors::"
  std::string robot = "FrankaRobot";      // the driver's robotName
  std::string ft_link = "end-effector";   // the F/T driver's linkName
};

struct SaiKeys {
  // SAI: the arm driver (written by the driver, read by the controller) ...
  std::string joint_positions, joint_velocities, joint_torques;
  // ... the ATI F/T driver ...
  std::string ft_force, ft_moment;
  // ... the command (written by the controller) and OpenSai's controller flag.
  std::string control_torques, controller_running;
  // robus extensions (docs/sai-redis.md): written by the controller (the counter of the command
  // and a token naming this controller's session, so that a driver's hold of an earlier,
  // vanished controller is not taken for this one's) ...
  std::string command_counter, controller_session;
  // ... by the driver (driver_status: "waiting", "running" or "hold:SESSION:REASON") ...
  std::string state_counter, applied_command_counter, driver_status, driver_identity;
  // ... and the lock-step handshake: the controller pushes its counter to `lockstep_go` after
  // its command, the driver pushes it to `lockstep_done` after the step.
  std::string lockstep_go, lockstep_done;
};

SaiKeys make_sai_keys(const KeyNames& names);

}  // namespace robus::sai
