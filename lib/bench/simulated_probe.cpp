#include "bench/simulated_probe.h"

#include <cmath>

#include "sim/bone_shadow.h"

namespace robus::bench {

namespace {

sim::ProbeGeometry geometry_of(int width, int height) {
  sim::ProbeGeometry g;
  g.width_px = width;
  g.height_px = height;
  return g;
}

}  // namespace

SimulatedProbe::SimulatedProbe(int width, int height)
    : geometry_(geometry_of(width, height)), simulator_(phantom_, geometry_) {}

bool SimulatedProbe::matches(const io::UltrasoundStream& us, double* calibration_error) const {
  const double error = (simulator_.image_to_probe() - us.image_to_probe).cwiseAbs().maxCoeff();
  if (calibration_error) *calibration_error = error;
  return error < 1e-6 && std::abs(simulator_.spacing_x_m() - us.spacing_x_m) < 1e-9;
}

std::vector<std::uint8_t> SimulatedProbe::fan_mask() const {
  return {simulator_.fan_mask().datastart, simulator_.fan_mask().dataend};
}

std::string SimulatedProbe::definition() const {
  return "pixels of the imaged area more than 1 mm beyond the first bone along their beam "
         "(the phantom's geometry, sim/bone_shadow.h)";
}

void SimulatedProbe::frame_truth(const Eigen::Isometry3d& probe_pose, const io::UltrasoundStream& us,
                                 std::vector<std::uint8_t>& shadow, std::vector<std::uint8_t>& fan) const {
  sim::BoneShadowTruth t =
      sim::bone_shadow_truth(phantom_, geometry_, probe_pose, us.image_to_probe, us.spacing_x_m, us.width, us.height);
  shadow = std::move(t.shadow);
  fan = std::move(t.fan);
}

}  // namespace robus::bench
