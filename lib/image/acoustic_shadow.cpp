#include "image/acoustic_shadow.h"

#include <algorithm>
#include <cmath>

namespace robus::image {

namespace {

// Least-squares line x = a + b y through (x_i, y_i).
bool fit_line(const std::vector<double>& x, const std::vector<double>& y, double& a, double& b) {
  const std::size_t n = x.size();
  if (n < 5) return false;
  double sy = 0, sx = 0, syy = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sy += y[i];
    sx += x[i];
    syy += y[i] * y[i];
    sxy += x[i] * y[i];
  }
  const double d = n * syy - sy * sy;
  if (std::abs(d) < 1e-9) return false;
  b = (n * sxy - sx * sy) / d;
  a = (sx - b * sy) / n;
  return true;
}

}  // namespace

FanGeometry estimate_fan(const std::vector<std::uint8_t>& mask, int w, int h) {
  FanGeometry f;
  if (mask.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h)) return f;
  std::vector<int> rows, left, right;
  for (int r = 0; r < h; ++r) {
    int l = -1, rr = -1;
    for (int c = 0; c < w; ++c)
      if (mask[static_cast<std::size_t>(r) * w + c]) {
        if (l < 0) l = c;
        rr = c;
      }
    if (l < 0) continue;
    rows.push_back(r);
    left.push_back(l);
    right.push_back(rr);
  }
  if (rows.size() < 20) return f;
  // The straight edges run from the top down to the fan's widest row; the bottom arc follows.
  const auto corner_l = std::min_element(left.begin(), left.end()) - left.begin();
  const auto corner_r = std::max_element(right.begin(), right.end()) - right.begin();
  auto edge = [&](long corner, const std::vector<int>& side, double& a, double& b) {
    std::vector<double> xs, ys;
    const long skip = std::max(2L, corner / 10);  // the top arc of the face
    for (long i = skip; i < corner - 1; ++i) {
      xs.push_back(side[static_cast<std::size_t>(i)]);
      ys.push_back(rows[static_cast<std::size_t>(i)]);
    }
    return fit_line(xs, ys, a, b);
  };
  double al = 0, bl = 0, ar = 0, br = 0;
  if (!edge(corner_l, left, al, bl) || !edge(corner_r, right, ar, br)) return f;
  if (!(br - bl > 0.05)) return f;  // parallel edges: a linear probe
  const double y0 = (ar - al) / (bl - br), x0 = al + bl * y0;
  if (!(y0 < rows.front())) return f;
  f.apex_x = x0;
  f.apex_y = y0;
  f.angle_min = std::atan(bl);
  f.angle_max = std::atan(br);
  f.r_min = 1e300;
  f.r_max = 0.0;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      if (mask[static_cast<std::size_t>(r) * w + c]) {
        const double d = std::hypot(c - x0, r - y0);
        f.r_min = std::min(f.r_min, d);
        f.r_max = std::max(f.r_max, d);
      }
  f.valid = true;
  return f;
}

void shadowed_samples(const std::vector<float>& v, const ShadowOptions& o, std::vector<std::uint8_t>& out) {
  const int n = static_cast<int>(v.size());
  out.assign(v.size(), 0);
  if (n == 0) return;
  const int half = std::max(0, o.smoothing_px / 2);
  std::vector<double> prefix(static_cast<std::size_t>(n) + 1, 0.0), mean(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) prefix[k + 1] = prefix[k] + v[k];
  for (int k = 0; k < n; ++k) {
    const int a = std::max(0, k - half), b = std::min(n - 1, k + half);
    mean[k] = (prefix[b + 1] - prefix[a]) / (b - a + 1);
  }
  int last_bright = -1;
  for (int k = 0; k < n;) {
    if (v[k] >= o.bright_level) last_bright = k;
    // The running mean turns dark up to `half` samples after the echo has ended.
    if (!(mean[k] < o.dark_level) || last_bright < 0 || k - last_bright > o.max_gap_px + half) {
      ++k;
      continue;
    }
    int e = k;
    while (e + 1 < n && mean[e + 1] < o.dark_level) ++e;
    if (e >= n - 1 - half || e - k + 1 >= o.min_run_px) {
      for (int j = last_bright + 1; j <= e; ++j) out[j] = 255;  // everything beneath the reflector
      last_bright = -1;
    }
    k = e + 1;
  }
}

ShadowStats detect_acoustic_shadow(const std::uint8_t* frame, int w, int h, const std::vector<std::uint8_t>& mask,
                                   const ShadowOptions& o, std::vector<std::uint8_t>* shadow, const FanGeometry* fan_in) {
  ShadowStats st;
  const std::size_t npx = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  const bool all = mask.size() != npx;
  auto in_mask = [&](int r, int c) { return r >= 0 && r < h && c >= 0 && c < w && (all || mask[static_cast<std::size_t>(r) * w + c]); };
  if (shadow) shadow->assign(npx, 0);
  const FanGeometry fan = fan_in ? *fan_in : (all ? FanGeometry{} : estimate_fan(mask, w, h));
  std::vector<float> values;
  std::vector<std::uint8_t> marks;
  // A beam without any echo above the dark level has no contact: it is not imaged area.
  auto has_echo = [&](const std::vector<float>& v) {
    return std::any_of(v.begin(), v.end(), [&](float x) { return x >= o.dark_level; });
  };
  if (!fan.valid) {
    // Linear image: the beams are the columns.
    std::vector<int> rows;
    for (int c = 0; c < w; ++c) {
      values.clear();
      rows.clear();
      for (int r = 0; r < h; ++r)
        if (in_mask(r, c)) {
          rows.push_back(r);
          values.push_back(frame[static_cast<std::size_t>(r) * w + c]);
        }
      if (!has_echo(values)) continue;
      st.imaged_pixels += static_cast<long>(rows.size());
      shadowed_samples(values, o, marks);
      for (std::size_t k = 0; k < rows.size(); ++k)
        if (marks[k]) {
          ++st.shadow_pixels;
          if (shadow) (*shadow)[static_cast<std::size_t>(rows[k]) * w + c] = 255;
        }
    }
    return st;
  }
  // Curvilinear: beams every <= 1 px at the far end, samples every 1 px along each.
  const double span = fan.angle_max - fan.angle_min;
  const int nb = std::max(2, static_cast<int>(std::ceil(span * fan.r_max)) + 1);
  const int ns = std::max(1, static_cast<int>(std::floor(fan.r_max - fan.r_min)) + 1);
  std::vector<std::uint8_t> beam_marks(static_cast<std::size_t>(nb) * ns, 0), contact(static_cast<std::size_t>(nb), 0);
  for (int b = 0; b < nb; ++b) {
    const double th = fan.angle_min + span * b / (nb - 1);
    const double dx = std::sin(th), dy = std::cos(th);
    values.clear();
    int first = -1;
    for (int s = 0; s < ns; ++s) {
      const double r = fan.r_min + s;
      const int c = static_cast<int>(std::lround(fan.apex_x + r * dx)), row = static_cast<int>(std::lround(fan.apex_y + r * dy));
      if (!in_mask(row, c)) {
        if (first >= 0) break;  // left the fan
        continue;
      }
      if (first < 0) first = s;
      values.push_back(frame[static_cast<std::size_t>(row) * w + c]);
    }
    if (first < 0 || !has_echo(values)) continue;
    contact[b] = 1;
    shadowed_samples(values, o, marks);
    for (std::size_t k = 0; k < marks.size(); ++k) beam_marks[static_cast<std::size_t>(b) * ns + first + k] = marks[k];
  }
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      if (!in_mask(r, c)) continue;
      const double th = std::atan2(c - fan.apex_x, r - fan.apex_y), rr = std::hypot(c - fan.apex_x, r - fan.apex_y);
      const int b = std::clamp(static_cast<int>(std::lround((th - fan.angle_min) / span * (nb - 1))), 0, nb - 1);
      if (!contact[b]) continue;
      ++st.imaged_pixels;
      const int s = std::clamp(static_cast<int>(std::lround(rr - fan.r_min)), 0, ns - 1);
      if (beam_marks[static_cast<std::size_t>(b) * ns + s]) {
        ++st.shadow_pixels;
        if (shadow) (*shadow)[static_cast<std::size_t>(r) * w + c] = 255;
      }
    }
  return st;
}

}  // namespace robus::image
