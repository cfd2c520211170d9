#include "sai/sai_keys.h"

namespace robus::sai {

SaiKeys make_sai_keys(const KeyNames& n) {
  const std::string p = n.prefix.empty() ? std::string() : n.prefix + "::";
  const std::string sensors = p + "sensors::" + n.robot + "::";
  const std::string robus = p + "robus::" + n.robot + "::";
  SaiKeys k;
  k.joint_positions = sensors + "joint_positions";
  k.joint_velocities = sensors + "joint_velocities";
  k.joint_torques = sensors + "joint_torques";
  k.ft_force = sensors + "ft_sensor::" + n.ft_link + "::force";
  k.ft_moment = sensors + "ft_sensor::" + n.ft_link + "::moment";
  k.control_torques = p + "commands::" + n.robot + "::control_torques";
  k.controller_running = p + "controllers::" + n.robot + "::is_running";
  k.command_counter = robus + "command_counter";
  k.controller_session = robus + "controller_session";
  k.state_counter = robus + "state_counter";
  k.applied_command_counter = robus + "applied_command_counter";
  k.driver_status = robus + "driver_status";
  k.driver_identity = robus + "driver_identity";
  k.lockstep_go = robus + "lockstep::go";
  k.lockstep_done = robus + "lockstep::done";
  return k;
}

}  // namespace robus::sai
