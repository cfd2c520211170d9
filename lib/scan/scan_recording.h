#pragma once
// The recording of a scan: every robot stream of the cycle (at the configured record rate) and
// every new ultrasound frame, into columns reserved before the loop starts (the cycle
// allocates nothing), and the robus session built from them at the end, in the phantom frame,
// with the safety events, the effective configuration, the calibration and the scan's outcome
// as metadata.
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "arm/arm_interface.h"
#include "arm/image_source.h"
#include "control/robot_model.h"
#include "control/unified_controller.h"
#include "io/session.h"
#include "scan/phantom_frame.h"
#include "scan/reference_trajectory.h"
#include "scan/scan_config.h"
#include "scan/scan_runner.h"
#include "scan/tracking_statistics.h"

namespace robus::scan {

// The ultrasound stream the recording makes room for.
struct ExpectedImages {
  bool images = false;          // any frames at all
  double rate_hz = 0.0;         // frames per second
  std::size_t frame_bytes = 0;  // width * height (8-bit)
};
// From what the image source announces (arm::ImageSource::stream_info(); none: no images).
ExpectedImages expected_images(const arm::ImageSource* source);

struct RecordingCapacity {
  std::size_t rows = 0;         // robot-stream samples
  std::size_t frames = 0;       // ultrasound frames
  std::size_t frame_bytes = 0;  // per frame
};
// Room for expected_s of arm time recorded every `record_every` cycles of dt, and for the
// expected images over the same time (at least 1 Hz), each with 16 to spare.
RecordingCapacity recording_capacity(double expected_s, double dt, int record_every, const ExpectedImages& images);

// Record every this many cycles of dt for record_rate_hz (at least every cycle).
int record_every_cycles(double record_rate_hz, double dt);

// Columns of the recording (phantom frame), row-major, appended per recorded cycle.
struct Recorder {
  std::vector<double> t, pos, quat, force, torque, q, dq, tau, cmd_tau, des_pos, des_quat, ref_pos, des_force, normal,
      phase, alpha, pos_err, ori_err, force_err;
  std::vector<double> image_t;
  std::vector<std::uint8_t> pixels;
  int width = 0, height = 0;
  double spacing_x = 0, spacing_y = 0;
  Eigen::Matrix4d image_to_probe = Eigen::Matrix4d::Identity();

  void reserve(const RecordingCapacity& capacity);
  // One recorded cycle. data: the task state; f_s, t_s: sensed force (bias removed) and torque
  // on the tissue, base frame; tau: the commanded torque; goal: the law's goal after the
  // generators; desired_force: F_d after modulation (base); n_b: the contact normal (base);
  // errors: the cycle's projected tracking errors (TrackingErrors::none() outside the follow
  // phase), recorded as they are (NaN where there is none).
  void add_cycle(double t, const control::RobotData& data, const Eigen::Vector3d& f_s, const Eigen::Vector3d& t_s,
                 const arm::JointState& js, const control::Vector7d& tau, const control::TaskGoal& goal,
                 const ReferenceSample& ref, const Eigen::Vector3d& desired_force, const Eigen::Vector3d& n_b,
                 double phase, double alpha, const PhantomFrame& frame, const TrackingErrors& errors);
  // The arm's newest frame, if it is new: the first one fixes the image geometry, frames of
  // another size are skipped.
  void add_image(const arm::UltrasoundFrame& frame);

 private:
  std::uint64_t last_frame_ = ~std::uint64_t(0);
};

io::Session build_session(const Recorder& recorder, const ScanConfig& config, const ReferenceTrajectory& reference,
                          const std::vector<SafetyEvent>& events, const ScanResult& result);

}  // namespace robus::scan
