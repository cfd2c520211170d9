#pragma once
// The fraction of shadowed image area in a scan session (the paper's argument for the
// under-rib sweep: ribs cast acoustic shadows, dark and non-diagnostic areas beneath them).
// Frames without an image (no contact) are left out; the imaged area is the probe's footprint
// in the frames (the fan); shadows are measured per frame by image/acoustic_shadow.h. The
// report knows no simulator: a caller that knows the probe (the digital phantom's simulated
// probe, lib/bench/simulated_probe.h) passes its fan, and, only when asked to compare, the true
// shadow of each frame, pixel by pixel.
#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "image/acoustic_shadow.h"
#include "io/session.h"

namespace robus::scan {

// A probe whose image geometry is known: when a session's image calibration is this probe's,
// its fan is the imaged area (instead of the footprint of the frames).
class KnownProbe {
 public:
  virtual ~KnownProbe() = default;
  virtual std::string name() const = 0;  // e.g. "the simulated probe"
  // Whether the stream's frames are this probe's (image_to_probe within 1e-6 m, the same pixel
  // spacing); `calibration_error` = the largest difference of image_to_probe (m).
  virtual bool matches(const io::UltrasoundStream& stream, double* calibration_error) const = 0;
  // width x height of the stream, 255 = inside the fan.
  virtual std::vector<std::uint8_t> fan_mask() const = 0;
};

// The true shadow of a frame, where the anatomy is known (the digital phantom's bones).
class ShadowTruth {
 public:
  virtual ~ShadowTruth() = default;
  virtual std::string definition() const = 0;
  // At this probe pose (phantom frame), for frames of `stream`'s calibration: shadow (255 =
  // beneath bone along its beam) and fan (255 = in the fan of a beam in contact), row-major.
  virtual void frame_truth(const Eigen::Isometry3d& probe_pose, const io::UltrasoundStream& stream,
                           std::vector<std::uint8_t>& shadow, std::vector<std::uint8_t>& fan) const = 0;
};

struct ShadowReportOptions {
  image::ShadowOptions detect;
  const KnownProbe* probe = nullptr;        // the probe the frames may come from (null: unknown)
  bool truth = false;                       // compare with the true shadow (needs truth_source and probe)
  const ShadowTruth* truth_source = nullptr;
  // Only frames whose probe position lies within `within_m` of this polyline (e.g. the rib
  // boundary of RIBS.json); empty = every frame.
  std::vector<Eigen::Vector3d> near;
  double within_m = 0.02;
  double t_from_s = -std::numeric_limits<double>::infinity();
  double t_to_s = std::numeric_limits<double>::infinity();
  int picture_frames = 4;                   // frames shown in the picture (the most shadowed ones)
};

struct FrameShadow {
  std::size_t index = 0;
  double t_s = 0.0;
  double fraction = 0.0;          // shadowed / imaged pixels of this frame
  double truth_fraction = -1.0;   // the same from the truth (-1 = not computed)
};

struct ShadowReport {
  std::size_t frames_total = 0, frames_empty = 0, frames_outside_selection = 0, frames_used = 0;
  long imaged_pixels = 0, shadow_pixels = 0;
  long frames_with_shadow = 0;    // frames with at least 1 % of their imaged area shadowed
  // Truth (when asked): pixels of the imaged area beneath bone, and the agreement of the measure.
  long truth_pixels = 0, truth_imaged_pixels = 0, true_positive = 0, false_positive = 0, false_negative = 0;
  std::string fan_source;
  std::string truth_definition;   // ShadowTruth::definition() when compared
  bool fan_is_curvilinear = false;
  std::vector<FrameShadow> frames;
  cv::Mat picture;                // BGR: the most shadowed frames with the shadow tinted
  double fraction() const { return imaged_pixels > 0 ? static_cast<double>(shadow_pixels) / imaged_pixels : 0.0; }
  double truth_fraction() const {
    return truth_imaged_pixels > 0 ? static_cast<double>(truth_pixels) / truth_imaged_pixels : 0.0;
  }
};

// `path` names the session in error messages (InputError: no ultrasound, no probe pose for the
// truth or the selection, a calibration that is not the known probe's for the truth).
ShadowReport measure_shadows(const io::Session& session, const std::string& path, const ShadowReportOptions& options);

nlohmann::json shadow_report_json(const ShadowReport& report, const ShadowReportOptions& options);

}  // namespace robus::scan
