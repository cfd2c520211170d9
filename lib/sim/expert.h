#pragma once
// A synthetic radiologist's detailed freehand exam of the digital phantom (the paper's
// "Freehand Baseline Scan"): areas of interest visited with redundant back-and-forth passes,
// dwells and slow-downs, transitions between areas (some sliding at low force, some lifting
// off), a push that follows the skin normal (5-20 N, more when still, less when sliding),
// hand tremor, narration as labelled time ranges. The force comes from the tissue-contact
// model at the probe pose the expert holds, sampled by a simulated F/T sensor at 1 kHz; the
// pose by a simulated tracker at 120 Hz (noise, dropouts); images at 7 Hz from a renderer.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "io/session.h"
#include "sim/phantom.h"
#include "sim/sensors.h"
#include "sim/tissue_contact.h"

namespace robus::sim {

// One planned move of the probe: from (x0, z0) to (x1, z1) on the skin.
struct ExamMove {
  std::string area;          // area of interest ("" for a transition)
  std::string organ, plane;  // narration
  std::string note;          // narration text
  double x0, z0, x1, z1;     // m, skin positions (phantom frame)
  double duration_s;
  double force_start_N, force_end_N;
  double tilt_t_rad = 0.0;   // beam tilt about the array axis t
  double tilt_b_rad = 0.0;   // beam tilt about the elevation axis b
  bool lift = false;         // transition in the air (no contact)
  bool dwell = false;        // probe held still (small wobble), pressing harder
};

struct ExpertOptions {
  std::uint64_t seed = 7;
  double control_rate_hz = 1000.0;  // F/T rate and the internal simulation step
  double image_rate_hz = 7.0;
  double time_scale = 1.0;          // < 1 shortens every move (tests)
  ForceTorqueSensorOptions ft;
  MotionCaptureOptions tracker;
  TissueContactOptions contact;
};

// Renders one B-mode frame for a probe pose into `pixels` (height x width, row-major).
struct FrameRenderer {
  int width = 0, height = 0;
  double spacing_x_m = 0.0, spacing_y_m = 0.0;
  Eigen::Matrix4d image_to_probe = Eigen::Matrix4d::Identity();
  std::function<void(const Eigen::Isometry3d& probe_pose, std::uint64_t frame_index,
                     std::uint8_t* pixels)> render;
};

// The default exam plan (about six minutes at time_scale 1).
std::vector<ExamMove> default_exam_plan(const Phantom& phantom);

// Probe pose for a skin position, plane and tilts, pressed `indentation` below the skin along
// the skin normal. Probe frame: x = t (array), y = b (elevation), z = n (toward the tail).
Eigen::Isometry3d probe_pose_on_skin(const Phantom& phantom, double x, double z,
                                     const std::string& plane, double tilt_t, double tilt_b,
                                     double indentation);

struct ExamResult {
  io::Session session;
  std::vector<ExamMove> plan;
  std::vector<double> move_start_s;   // start time of every move
  double duration_s = 0.0;
  double path_length_m = 0.0;         // true probe path in contact
};

// Run the exam. `renderer` may be null (no ultrasound stream). `on_progress(fraction)`.
ExamResult simulate_freehand_exam(const Phantom& phantom, const ExpertOptions& options,
                                  const FrameRenderer* renderer,
                                  const std::function<void(double)>& on_progress = {});

}  // namespace robus::sim
