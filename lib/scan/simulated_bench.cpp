#include "scan/simulated_bench.h"

namespace robus::scan {

sim::SimulatedArmOptions simulated_arm_options(const ScanConfig& config) {
  sim::SimulatedArmOptions so;
  so.base_from_phantom = config.base_from_phantom;
  so.initial_q = config.sim.initial_q;
  so.joint_damping = config.sim.joint_damping;
  so.joint_friction = config.sim.joint_friction;
  so.payload_error_kg = config.sim.payload_error_kg;
  so.torque_noise_Nm = config.sim.torque_noise_Nm;
  so.seed = config.sim.seed;
  so.ft.seed = config.sim.seed + 11;
  so.images = config.sim.images;
  so.image_rate_hz = config.sim.image_rate_hz;
  so.probe.width_px = config.sim.image_width;
  so.probe.height_px = config.sim.image_height;
  so.fault_ft_nonfinite_at_s = config.sim.fault_ft_nonfinite_at_s;
  so.fault_ft_freeze_at_s = config.sim.fault_ft_freeze_at_s;
  return so;
}

}  // namespace robus::scan
