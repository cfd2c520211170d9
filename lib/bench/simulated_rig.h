#pragma once
// `record-freehand --simulate` (part of the simulated bench, lib/bench): the digital phantom's expert (sim::simulate_freehand_exam)
// played in real time through loopback protocol peers - an RDT sensor carrying the expert's
// force as raw counts in the F/T sensor's frame, an OpenIGTLink server carrying the tracked
// marker pose (mm, tracker frame) and B-mode frames rendered at the tracked pose - so the
// recording path (sockets, clock, journal, calibration) is exactly the one used with real
// devices. The rig's calibration is deliberately not the identity.
#include <memory>

#include "record/calibration.h"
#include "record/peers.h"
#include "sim/expert.h"

namespace robus::record {
struct RecorderOptions;
}

namespace robus::bench {

using record::Calibration;

struct SimulatedRigOptions {
  std::uint64_t seed = 1;
  double time_scale = 1.0;
  int image_width = 256, image_height = 256;
  double image_rate_hz = 7.0;
  bool images = true;
};

class SimulatedRig {
 public:
  explicit SimulatedRig(const SimulatedRigOptions& options);
  ~SimulatedRig();
  int ft_port() const { return ft_->port(); }
  int igtl_port() const { return igtl_->port(); }
  const Calibration& calibration() const { return calibration_; }
  double duration_s() const { return exam_.duration_s; }
  const sim::ExamResult& exam() const { return exam_; }
  // Time zero of the exam (both peers play from it).
  std::chrono::steady_clock::time_point epoch() const { return epoch_; }
  // Narration of the expert, for the recorder's stdin replacement: (t, line).
  std::vector<std::pair<double, std::string>> narration() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  sim::ExamResult exam_;
  Calibration calibration_;
  std::chrono::steady_clock::time_point epoch_;
  std::unique_ptr<record::RdtSensorPeer> ft_;
  std::unique_ptr<record::IgtlServerPeer> igtl_;
};

// Points the recorder's sources, calibration, narration and (when not set) duration at the rig.
void configure_for_rig(record::RecorderOptions& o, const SimulatedRig& rig);

// The simulated rig's calibration (marker 12 cm up the handle, sensor 9 cm behind the face and
// turned 30 degrees, tracker off to the side of the phantom).
Calibration simulated_rig_calibration();

}  // namespace robus::bench
