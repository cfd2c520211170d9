#pragma once
// The simulated arm of a scan configuration (`--arm sim`): the options every arm-facing tool
// builds its sim::SimulatedArm from, so execute-scan and probe-ribs drive the same bench.
#include "scan/scan_config.h"
#include "sim/simulated_arm.h"

namespace robus::scan {

sim::SimulatedArmOptions simulated_arm_options(const ScanConfig& config);

}  // namespace robus::scan
