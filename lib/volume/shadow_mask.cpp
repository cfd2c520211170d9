#include "volume/shadow_mask.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/errors.h"

namespace robus::volume {

namespace {

// Least-squares line x = a + b y through (y, x) pairs.
void fit_line(const std::vector<std::pair<double, double>>& yx, double* a, double* b) {
  double sy = 0, sx = 0, syy = 0, syx = 0;
  for (const auto& [y, x] : yx) { sy += y; sx += x; syy += y * y; syx += y * x; }
  const double n = static_cast<double>(yx.size());
  const double d = n * syy - sy * sy;
  *b = d != 0 ? (n * syx - sy * sx) / d : 0.0;
  *a = (sx - *b * sy) / n;
}

}  // namespace

BeamGeometry beam_geometry_from_footprint(const std::vector<std::uint8_t>& m, int width, int height) {
  BeamGeometry g;
  std::vector<int> left(static_cast<std::size_t>(height), -1), right(static_cast<std::size_t>(height), -1);
  g.row_min = height;
  g.row_max = -1;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      if (m[static_cast<std::size_t>(y) * width + x]) {
        if (left[static_cast<std::size_t>(y)] < 0) left[static_cast<std::size_t>(y)] = x;
        right[static_cast<std::size_t>(y)] = x;
        g.row_min = std::min(g.row_min, y);
        g.row_max = std::max(g.row_max, y);
      }
  if (g.row_max - g.row_min < 10) throw RuntimeFailure("shadow detection: the footprint is too small to find the scan lines");
  // The side edges are straight between the curved top and bottom of a fan.
  const int r0 = g.row_min + (g.row_max - g.row_min) * 3 / 10, r1 = g.row_min + (g.row_max - g.row_min) * 7 / 10;
  std::vector<std::pair<double, double>> lp, rp;
  for (int y = r0; y <= r1; ++y)
    if (left[static_cast<std::size_t>(y)] >= 0) {
      lp.emplace_back(y, left[static_cast<std::size_t>(y)]);
      rp.emplace_back(y, right[static_cast<std::size_t>(y)] + 1.0);  // the pixel's far edge
    }
  if (lp.size() < 5) throw RuntimeFailure("shadow detection: the footprint is too small to find the scan lines");
  double al, bl, ar, br;
  fit_line(lp, &al, &bl);
  fit_line(rp, &ar, &br);
  // Edges within 0.1 degree of parallel: a linear array.
  if (std::abs(bl - br) < 2e-3) {
    g.fan = false;
    g.column_min = width;
    g.column_max = -1;
    for (int y = g.row_min; y <= g.row_max; ++y)
      if (left[static_cast<std::size_t>(y)] >= 0) {
        g.column_min = std::min(g.column_min, left[static_cast<std::size_t>(y)]);
        g.column_max = std::max(g.column_max, right[static_cast<std::size_t>(y)]);
      }
    return g;
  }
  g.fan = true;
  const double ya = (ar - al) / (bl - br);
  // The left edge is at the pixels' left side, the right edge one pixel further: the apex is
  // on the column between them, half a pixel left of the edge's mean.
  g.apex = Eigen::Vector2d(al + bl * ya - 0.5, ya);
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  std::size_t n = 0;
  for (int y = g.row_min; y <= g.row_max; ++y)
    for (int x = 0; x < width; ++x)
      if (m[static_cast<std::size_t>(y) * width + x]) { centre += Eigen::Vector2d(x, y); ++n; }
  centre /= static_cast<double>(n);
  g.axis = (centre - g.apex).normalized();
  g.angle_min = 1e300;
  g.angle_max = -1e300;
  g.radius_min = 1e300;
  g.radius_max = 0;
  const Eigen::Vector2d perp(g.axis[1], -g.axis[0]);  // +angle toward +column for axis +row
  for (int y = g.row_min; y <= g.row_max; ++y)
    for (int x = 0; x < width; ++x)
      if (m[static_cast<std::size_t>(y) * width + x]) {
        const Eigen::Vector2d d = Eigen::Vector2d(x, y) - g.apex;
        const double a = std::atan2(d.dot(perp), d.dot(g.axis));
        g.angle_min = std::min(g.angle_min, a);
        g.angle_max = std::max(g.angle_max, a);
        g.radius_min = std::min(g.radius_min, d.norm());
        g.radius_max = std::max(g.radius_max, d.norm());
      }
  return g;
}

ShadowDetector::ShadowDetector(const std::vector<std::uint8_t>& footprint, int width, int height, double pixel_mm,
                               const ShadowOptions& options)
    : geometry_(beam_geometry_from_footprint(footprint, width, height)),
      options_(options),
      width_(width),
      height_(height),
      pixel_mm_(pixel_mm),
      footprint_(footprint) {
  if (!(pixel_mm > 0)) throw RuntimeFailure("shadow detection: the pixel size is not positive");
  const std::size_t n = static_cast<std::size_t>(width) * height;
  pixel_beam_.assign(n, -1);
  pixel_sample_.assign(n, -1);
  const BeamGeometry& g = geometry_;
  const Eigen::Vector2d perp(g.axis[1], -g.axis[0]);
  auto inside = [&](int x, int y) { return x >= 0 && y >= 0 && x < width && y < height && footprint[static_cast<std::size_t>(y) * width + x]; };
  if (g.fan) {
    // One pixel between beams at the far end of the fan, one pixel between samples.
    const double step = 1.0 / g.radius_max;
    const int count = static_cast<int>(std::ceil((g.angle_max - g.angle_min) / step)) + 1;
    const int samples = static_cast<int>(std::ceil(g.radius_max - g.radius_min)) + 1;
    beams_.resize(static_cast<std::size_t>(count));
    for (int b = 0; b < count; ++b) {
      Beam& beam = beams_[static_cast<std::size_t>(b)];
      beam.position = g.angle_min + b * step;
      const Eigen::Vector2d dir = std::cos(beam.position) * g.axis + std::sin(beam.position) * perp;
      beam.samples.assign(static_cast<std::size_t>(samples), -1);
      for (int k = 0; k < samples; ++k) {
        const Eigen::Vector2d p = g.apex + (g.radius_min + k) * dir;
        const int x = static_cast<int>(std::lround(p[0])), y = static_cast<int>(std::lround(p[1]));
        if (inside(x, y)) beam.samples[static_cast<std::size_t>(k)] = y * width + x;
      }
    }
    // Beams within the margin of each other at each depth.
    reach_.resize(static_cast<std::size_t>(samples));
    for (int k = 0; k < samples; ++k)
      reach_[static_cast<std::size_t>(k)] = static_cast<int>(std::floor(options.margin_mm / pixel_mm / (g.radius_min + k) / step));
    for (int y = g.row_min; y <= g.row_max; ++y)
      for (int x = 0; x < width; ++x) {
        if (!inside(x, y)) continue;
        const Eigen::Vector2d d = Eigen::Vector2d(x, y) - g.apex;
        const double a = std::atan2(d.dot(perp), d.dot(g.axis));
        const std::size_t i = static_cast<std::size_t>(y) * width + x;
        pixel_beam_[i] = std::clamp(static_cast<int>(std::lround((a - g.angle_min) / step)), 0, count - 1);
        pixel_sample_[i] = std::clamp(static_cast<int>(std::lround(d.norm() - g.radius_min)), 0, samples - 1);
      }
  } else {
    const int count = g.column_max - g.column_min + 1;
    const int samples = g.row_max - g.row_min + 1;
    reach_.assign(static_cast<std::size_t>(samples), static_cast<int>(std::floor(options.margin_mm / pixel_mm)));
    beams_.resize(static_cast<std::size_t>(count));
    for (int b = 0; b < count; ++b) {
      Beam& beam = beams_[static_cast<std::size_t>(b)];
      beam.position = g.column_min + b;
      beam.samples.assign(static_cast<std::size_t>(samples), -1);
      for (int k = 0; k < samples; ++k) {
        const int x = g.column_min + b, y = g.row_min + k;
        if (!inside(x, y)) continue;
        const std::size_t i = static_cast<std::size_t>(y) * width + x;
        beam.samples[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(i);
        pixel_beam_[i] = b;
        pixel_sample_[i] = k;
      }
    }
  }
}

std::size_t ShadowDetector::mask_frame(const std::uint8_t* frame, std::uint8_t* mask) const {
  const std::size_t n = static_cast<std::size_t>(width_) * height_;
  // Tissue level: median of the frame's non-zero footprint pixels.
  std::array<std::size_t, 256> hist{};
  std::size_t lit = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (footprint_[i] && frame[i]) { ++hist[frame[i]]; ++lit; }
  std::size_t left_out = 0;
  if (lit == 0) {
    for (std::size_t i = 0; i < n; ++i) { mask[i] = 0; left_out += footprint_[i] != 0; }
    return left_out;
  }
  int median = 1;
  for (std::size_t c = 0; median < 256; ++median) {
    c += hist[static_cast<std::size_t>(median)];
    if (2 * c >= lit) break;
  }
  const double dark = options_.dark_fraction * median;
  const int window = std::max(1, static_cast<int>(std::lround(options_.window_mm / pixel_mm_)));
  const double min_run = options_.min_length_mm / pixel_mm_;
  const int beams = static_cast<int>(beams_.size());
  std::vector<int> start(static_cast<std::size_t>(beams), 0);  // first shadowed sample (= samples: none)
  std::vector<double> sum, cnt;
  for (int b = 0; b < beams; ++b) {
    const auto& s = beams_[static_cast<std::size_t>(b)].samples;
    const int k_count = static_cast<int>(s.size());
    start[static_cast<std::size_t>(b)] = k_count;
    int first = -1, last = -1;
    for (int k = 0; k < k_count; ++k)
      if (s[static_cast<std::size_t>(k)] >= 0) { if (first < 0) first = k; last = k; }
    if (first < 0) continue;
    // Suffix sums of the beam's samples (valid ones) for the look-ahead means.
    sum.assign(static_cast<std::size_t>(k_count + 1), 0.0);
    cnt.assign(static_cast<std::size_t>(k_count + 1), 0.0);
    for (int k = k_count - 1; k >= 0; --k) {
      const std::int32_t p = s[static_cast<std::size_t>(k)];
      sum[static_cast<std::size_t>(k)] = sum[static_cast<std::size_t>(k + 1)] + (p >= 0 ? frame[p] : 0);
      cnt[static_cast<std::size_t>(k)] = cnt[static_cast<std::size_t>(k + 1)] + (p >= 0 ? 1 : 0);
    }
    int run = last + 1;
    for (int k = last; k >= first; --k) {
      const int e = std::min(k_count, k + window);
      const double c = cnt[static_cast<std::size_t>(k)] - cnt[static_cast<std::size_t>(e)];
      if (c <= 0) { run = k; continue; }
      const double mean = (sum[static_cast<std::size_t>(k)] - sum[static_cast<std::size_t>(e)]) / c;
      if (mean >= dark) break;
      run = k;
    }
    // A whole dark beam (no contact) is shadow whatever its length.
    if (run <= last && (last + 1 - run >= min_run || run == first)) {
      // The look-ahead window turns dark before the shadow begins: the shadow starts at the
      // run's first sample that is dark itself.
      int k = run;
      while (k < last && (s[static_cast<std::size_t>(k)] < 0 || frame[s[static_cast<std::size_t>(k)]] >= dark)) ++k;
      start[static_cast<std::size_t>(b)] = k;
    }
  }
  // Widen each shadow across the beams by the margin, the same in mm at every depth.
  const int k_count = beams ? static_cast<int>(beams_[0].samples.size()) : 0;
  std::vector<std::uint8_t> shadow(static_cast<std::size_t>(beams) * k_count, 0);
  for (int b = 0; b < beams; ++b)
    for (int k = start[static_cast<std::size_t>(b)]; k < k_count; ++k) {
      const int nb = reach_[static_cast<std::size_t>(k)];
      for (int c = std::max(0, b - nb); c <= std::min(beams - 1, b + nb); ++c) shadow[static_cast<std::size_t>(c) * k_count + k] = 1;
    }
  for (std::size_t i = 0; i < n; ++i) {
    if (!footprint_[i]) { mask[i] = 0; continue; }
    const int b = pixel_beam_[i];
    const bool dark_here = b >= 0 && shadow[static_cast<std::size_t>(b) * k_count + pixel_sample_[i]];
    mask[i] = dark_here ? 0 : 1;
    left_out += dark_here;
  }
  return left_out;
}

}  // namespace robus::volume
