#pragma once
// The digital phantom's simulated probe as the shadow report sees it (lib/scan/shadow_report.h):
// its fan and calibration (sim/bmode.h), and the geometric shadow truth of the phantom's bones
// (sim/bone_shadow.h). shadow-fraction passes the truth only with --truth.
#include <string>
#include <vector>

#include "scan/shadow_report.h"
#include "sim/bmode.h"
#include "sim/phantom.h"

namespace robus::bench {

class SimulatedProbe : public scan::KnownProbe, public scan::ShadowTruth {
 public:
  // For frames of width x height pixels (the simulated probe renders at any size).
  SimulatedProbe(int width, int height);
  std::string name() const override { return "the simulated probe"; }
  bool matches(const io::UltrasoundStream& stream, double* calibration_error) const override;
  std::vector<std::uint8_t> fan_mask() const override;
  std::string definition() const override;
  void frame_truth(const Eigen::Isometry3d& probe_pose, const io::UltrasoundStream& stream,
                   std::vector<std::uint8_t>& shadow, std::vector<std::uint8_t>& fan) const override;

 private:
  sim::Phantom phantom_;
  sim::ProbeGeometry geometry_;
  sim::BModeSimulator simulator_;
};

}  // namespace robus::bench
