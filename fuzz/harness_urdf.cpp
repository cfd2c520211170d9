// Harness urdf: robot descriptions through load_robot_model (urdfdom, the serial-chain checks and
// MuJoCo's compiler), as execute-scan and arm-sim load a --robot URDF, with the default scan
// configuration's tip link and tool.
#include "fuzz_support.h"
#include "scan/robot_loader.h"

ROBUS_FUZZ_HARNESS(urdf) {
  robus::robot::UrdfText urdf;
  urdf.text = robus::fuzz::input_bytes(data, size);
  urdf.source = "input.urdf";
  static const robus::scan::ScanConfig config;
  return robus::fuzz::read_or_refuse("urdf", urdf.source, [&] { robus::scan::load_robot_model(urdf, config); });
}
