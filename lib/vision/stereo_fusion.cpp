// Fusion of a static scene's stereo frames (see stereo_fusion.h).
#include "vision/stereo_fusion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/errors.h"

namespace robus::vision {
namespace {

// The median of v (sorted in place); v not empty.
float median_of(std::vector<float>& v) {
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  const float hi = v[m];
  if (v.size() % 2 == 1) return hi;
  const float lo = *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m));
  return 0.5f * (lo + hi);
}

}  // namespace

StereoFusion::StereoFusion(const StereoFusionOptions& o) : options_(o) {
  if (!(o.min_valid_fraction >= 0.0 && o.min_valid_fraction <= 1.0))
    throw UsageError("--fuse-min-valid must be 0..1");
  if (std::isnan(o.max_spread_px)) throw UsageError("--fuse-max-spread must be a number");
  if (!(o.inlier_px >= 0.0)) throw UsageError("--fuse-inlier must be >= 0");
}

void StereoFusion::add(const StereoCloud& f) {
  if (f.disparity.type() != CV_32F || f.disparity.cols != f.width || f.disparity.rows != f.height ||
      f.colors.size() != static_cast<std::size_t>(f.width) * f.height)
    throw std::invalid_argument("StereoFusion::add: not a cloud of compute_stereo_cloud");
  if (disparities_.empty()) {
    width_ = f.width;
    height_ = f.height;
    color_sum_.assign(f.colors.size(), {0.0, 0.0, 0.0});
  } else if (f.width != width_ || f.height != height_) {
    throw std::invalid_argument("StereoFusion::add: frames of different sizes");
  }
  disparities_.push_back(f.disparity.clone());
  for (std::size_t i = 0; i < f.colors.size(); ++i)
    for (int k = 0; k < 3; ++k) color_sum_[i][k] += f.colors[i][k];
}

StereoCloud StereoFusion::fuse(const StereoCalibration& cal, const StereoMatchOptions& match, StereoFusionStats* stats) const {
  if (disparities_.empty()) throw std::logic_error("StereoFusion::fuse: no frames");
  const std::size_t frames = disparities_.size();
  const std::size_t need = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(options_.min_valid_fraction * frames - 1e-9)));
  StereoFusionStats st;
  st.frames = frames;
  StereoCloud out;
  out.width = width_;
  out.height = height_;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  out.disparity = cv::Mat(height_, width_, CV_32F, cv::Scalar(nan));
  std::vector<float> d, dev;
  d.reserve(frames);
  dev.reserve(frames);
  for (int y = 0; y < height_; ++y) {
    float* dst = out.disparity.ptr<float>(y);
    for (int x = 0; x < width_; ++x) {
      d.clear();
      for (const auto& m : disparities_) {
        const float v = m.at<float>(y, x);
        if (!std::isnan(v)) d.push_back(v);
      }
      if (d.size() < need) {
        ++st.too_few;
        continue;
      }
      const float med = median_of(d);
      dev.clear();
      for (float v : d) dev.push_back(std::abs(v - med));
      if (options_.max_spread_px >= 0.0 && median_of(dev) > options_.max_spread_px) {
        ++st.spread;
        continue;
      }
      float fused = med;
      if (options_.inlier_px > 0.0) {
        double sum = 0.0;
        int n = 0;
        for (float v : d)
          if (std::abs(v - med) <= options_.inlier_px) {
            sum += v;
            ++n;
          }
        fused = static_cast<float>(sum / n);  // n >= 1: the median's own sample is within
      }
      dst[x] = fused;
      ++st.fused;
    }
  }
  out.no_match = st.too_few + st.spread;
  out.colors.resize(color_sum_.size());
  for (std::size_t i = 0; i < color_sum_.size(); ++i)
    for (int k = 0; k < 3; ++k)
      out.colors[i][k] = static_cast<std::uint8_t>(std::clamp(std::lround(color_sum_[i][k] / frames), 0L, 255L));
  reproject_disparity(out, cal, match);
  if (stats) *stats = st;
  return out;
}

}  // namespace robus::vision
