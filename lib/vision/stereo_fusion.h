#pragma once
// One cloud of a static scene from the clouds of several stereo frames taken by a fixed rig: per
// rectified left pixel, the median of the frames' disparities (the frames' pixel noise is
// independent, so the median's spread shrinks about as 1/sqrt(frames) and a frame's mismatch is
// outvoted), kept when
//   - enough frames matched the pixel (`min_valid_fraction` of them; a pixel seen in one frame of
//     ten is a lucky match, not a surface), and
//   - the frames agree: the median absolute deviation of its disparities is at most
//     `max_spread_px` (a flickering pixel, e.g. at a depth edge, is dropped),
// and the fused disparity is the mean of the frames' disparities within `inlier_px` of that median:
// robust like the median, and finer than SGBM's 1/16 px steps (the frames' noise dithers the
// steps, their mean resolves between them, where the median of quantized values cannot),
// then reprojected like one pair's disparity (stereo_matching.h, reproject_disparity); the colour
// of a pixel is its mean over the frames. The layout stays organized (one point per rectified
// left pixel, NaN where nothing was kept).
#include <array>
#include <cstddef>
#include <vector>

#include <opencv2/core.hpp>

#include "vision/stereo_calibration.h"
#include "vision/stereo_matching.h"

namespace robus::vision {

struct StereoFusionOptions {
  double min_valid_fraction = 0.5;  // of the frames, 0..1
  double max_spread_px = 0.5;       // median absolute deviation of a pixel's disparities; < 0: no limit
  double inlier_px = 0.25;          // mean of the disparities this close to the median; 0: the median itself
};

struct StereoFusionStats {
  std::size_t frames = 0;
  std::size_t fused = 0;      // pixels with a fused disparity (before the depth limits)
  std::size_t too_few = 0;    // matched in fewer frames than min_valid_fraction (0 frames included)
  std::size_t spread = 0;     // the frames disagreed
};

// Collects the frames (their disparities, 4 bytes per pixel and frame, and a colour sum; the points
// are not kept), then fuses.
class StereoFusion {
 public:
  explicit StereoFusion(const StereoFusionOptions& options = {});
  // One frame's cloud (compute_stereo_cloud). std::invalid_argument when its size differs from the first's.
  void add(const StereoCloud& frame);
  std::size_t frames() const { return disparities_.size(); }
  // The fused cloud in the left camera's frame; `stats` if given. std::logic_error without frames.
  StereoCloud fuse(const StereoCalibration& calibration, const StereoMatchOptions& match,
                   StereoFusionStats* stats = nullptr) const;

 private:
  StereoFusionOptions options_;
  int width_ = 0, height_ = 0;
  std::vector<cv::Mat> disparities_;               // CV_32F each, NaN where none
  std::vector<std::array<double, 3>> color_sum_;   // per pixel
};

}  // namespace robus::vision
