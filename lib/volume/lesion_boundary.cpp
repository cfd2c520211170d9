#include "volume/lesion_boundary.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

namespace robus::volume {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Unit directions spread evenly over the sphere (Fibonacci lattice).
std::vector<Eigen::Vector3d> fibonacci_sphere(int n) {
  std::vector<Eigen::Vector3d> u(static_cast<std::size_t>(n));
  const double golden = M_PI * (1.0 + std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n, s = std::sqrt(std::max(0.0, 1.0 - z * z)), a = golden * (i + 0.5);
    u[static_cast<std::size_t>(i)] = Eigen::Vector3d(s * std::cos(a), s * std::sin(a), z);
  }
  return u;
}

double median_of(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2) return *mid;
  return 0.5 * (*mid + *std::max_element(v.begin(), mid));
}

struct Sampler {
  const io::ImageFile& v;
  bool bright;
  Eigen::Matrix3d to_index;  // mm offsets -> voxel indices
  Sampler(const io::ImageFile& volume, bool b) : v(volume), bright(b) {
    to_index = (volume.direction * volume.spacing.asDiagonal()).inverse();
  }
  Eigen::Vector3d index(const Eigen::Vector3d& p) const { return to_index * (p - v.origin); }
  // Trilinear interpolation over the voxels with ultrasound (lesion on the bright side); NaN
  // where none of the eight has any.
  double at(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d q = index(p);
    const int x0 = static_cast<int>(std::floor(q[0])), y0 = static_cast<int>(std::floor(q[1])), z0 = static_cast<int>(std::floor(q[2]));
    const double fx = q[0] - x0, fy = q[1] - y0, fz = q[2] - z0;
    double s = 0, w = 0;
    for (int c = 0; c < 8; ++c) {
      const int x = x0 + (c & 1), y = y0 + (c >> 1 & 1), z = z0 + (c >> 2 & 1);
      if (x < 0 || y < 0 || z < 0 || x >= v.size[0] || y >= v.size[1] || z >= v.size[2]) continue;
      const std::uint8_t val = v.voxels[static_cast<std::size_t>(x) + static_cast<std::size_t>(v.size[0]) * (y + static_cast<std::size_t>(v.size[1]) * z)];
      if (!val) continue;
      const double wc = (c & 1 ? fx : 1 - fx) * (c >> 1 & 1 ? fy : 1 - fy) * (c >> 2 & 1 ? fz : 1 - fz);
      s += wc * (bright ? val : 255.0 - val);
      w += wc;
    }
    return w > 1e-6 ? s / w : kNaN;
  }
};

}  // namespace

nlohmann::json RadialBoundary::to_json() const {
  return {{"method", method},
          {"refined", applied},
          {"centre_mm", {centre_mm[0], centre_mm[1], centre_mm[2]}},
          {"inside_level", inside_level},
          {"outside_level", outside_level},
          {"rays", rays},
          {"rays_border_echo", rays_border_echo},
          {"rays_without_edge", rays_without_edge},
          {"radius_mm", {{"mean", mean_radius_mm}, {"min", min_radius_mm}, {"max", max_radius_mm}}}};
}

RadialBoundary refine_boundary_radially(const io::ImageFile& v, bool bright, const std::array<int, 6>& box,
                                        std::vector<std::uint8_t>* mask, const RadialBoundaryOptions& o) {
  RadialBoundary result;
  result.method = "radial";
  const Sampler sampler(v, bright);
  const int n = std::max(12, o.directions);
  const std::vector<Eigen::Vector3d> u = fibonacci_sphere(n);
  // Neighbour lists: the pooling cone, and the closest rays for interpolating radii.
  const double cos_pool = std::cos(o.pooling_angle_deg * M_PI / 180.0);
  const double cos_near = std::cos(1.5 * std::sqrt(4.0 * M_PI / n));
  std::vector<std::vector<int>> pool(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (u[static_cast<std::size_t>(i)].dot(u[static_cast<std::size_t>(j)]) >= cos_pool) pool[static_cast<std::size_t>(i)].push_back(j);
  const double voxel_mm3 = v.spacing.prod() * std::abs(v.direction.determinant());
  auto point_of = [&](int x, int y, int z) {
    return Eigen::Vector3d(v.origin + v.direction * Eigen::Vector3d(x * v.spacing[0], y * v.spacing[1], z * v.spacing[2]));
  };
  const int nx = v.size[0], ny = v.size[1];
  auto idx = [&](int x, int y, int z) { return static_cast<std::size_t>(x) + static_cast<std::size_t>(nx) * (y + static_cast<std::size_t>(ny) * z); };
  for (int pass = 0; pass < std::max(1, o.passes); ++pass) {
    // Centre and equivalent radius of the current mask.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    std::size_t count = 0;
    for (int z = box[4]; z <= box[5]; ++z)
      for (int y = box[2]; y <= box[3]; ++y)
        for (int x = box[0]; x <= box[1]; ++x)
          if ((*mask)[idx(x, y, z)]) { c += point_of(x, y, z); ++count; }
    if (count == 0) return result;
    c /= static_cast<double>(count);
    const double R = std::cbrt(3.0 * count * voxel_mm3 / (4.0 * M_PI));
    const double t_max = 2.0 * R + 6.0;
    const int samples = static_cast<int>(std::ceil(t_max / o.step_mm)) + 1;
    std::vector<double> prof(static_cast<std::size_t>(n) * samples);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < samples; ++k)
        prof[static_cast<std::size_t>(i) * samples + k] = sampler.at(c + (k * o.step_mm) * u[static_cast<std::size_t>(i)]);
    // Levels: the interior (20-60 % of R, every ray) and the surroundings (mean profile 2.5-6 mm beyond R).
    std::vector<double> interior;
    std::vector<double> mean_profile(static_cast<std::size_t>(samples), kNaN), around;
    for (int k = 0; k < samples; ++k) {
      double s = 0, m = 0;
      for (int i = 0; i < n; ++i) {
        const double p = prof[static_cast<std::size_t>(i) * samples + k];
        if (std::isfinite(p)) { s += p; ++m; }
      }
      if (m > 0) mean_profile[static_cast<std::size_t>(k)] = s / m;
      const double t = k * o.step_mm;
      if (t >= 0.2 * R && t <= 0.6 * R)
        for (int i = 0; i < n; ++i) interior.push_back(prof[static_cast<std::size_t>(i) * samples + k]);
      if (t >= R + 2.5 && t <= R + 6.0) around.push_back(mean_profile[static_cast<std::size_t>(k)]);
    }
    // Medians: dark lines or bright specks inside or around the lesion do not move them.
    const double inside = median_of(interior), outside = median_of(around);
    const double contrast = inside - outside;
    if (!std::isfinite(inside) || !std::isfinite(outside) || !(contrast > 0)) return result;
    // Pooled profiles.
    std::vector<double> pooled(static_cast<std::size_t>(n) * samples, kNaN);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < samples; ++k) {
        double s = 0, m = 0;
        for (int j : pool[static_cast<std::size_t>(i)]) {
          const double p = prof[static_cast<std::size_t>(j) * samples + k];
          if (std::isfinite(p)) { s += p; ++m; }
        }
        if (m > 0) pooled[static_cast<std::size_t>(i) * samples + k] = s / m;
      }
    // Edge on each ray.
    const int k_start = std::max(1, static_cast<int>(std::ceil(o.min_radius_fraction * R / o.step_mm)));
    const int k_below = std::max(1, static_cast<int>(std::lround(o.below_mm / o.step_mm)));
    const int k_crest = std::max(1, static_cast<int>(std::lround(o.crest_search_mm / o.step_mm)));
    const int k_step = std::max(1, static_cast<int>(std::lround(o.step_scale_mm / o.step_mm)));
    std::vector<double> radius(static_cast<std::size_t>(n), kNaN);
    int echo_rays = 0, no_edge = 0;
    std::vector<double> local;
    for (int i = 0; i < n; ++i) {
      const double* p = &pooled[static_cast<std::size_t>(i) * samples];
      // The surroundings in this ray's direction (they differ around a lesion: another organ,
      // more or fewer views); none there: the global level.
      local.clear();
      for (int k = 0; k < samples; ++k)
        if (k * o.step_mm >= R + 2.5 && k * o.step_mm <= R + 6.0) local.push_back(p[k]);
      double around_here = median_of(local);
      if (!std::isfinite(around_here)) around_here = outside;
      if (inside - around_here < o.min_contrast_fraction * contrast) { ++no_edge; continue; }
      const double half = 0.5 * (inside + around_here);
      // Candidates: every start of a run below the half-level at least below_mm long. Within
      // R + 6 mm the strongest step wins (a darker patch or a cut inside the lesion, followed
      // by lesion again, is a weaker step than the lesion's edge); beyond, the first.
      int edge = -1, first = -1;
      double best_step = -1e300;
      for (int k = k_start; k + k_below <= samples; ++k) {
        if (std::isfinite(p[k - 1]) && p[k - 1] < half) continue;  // not the start of a run
        bool below = true;
        for (int m = k; m < k + k_below && below; ++m) below = std::isfinite(p[m]) && p[m] < half;
        if (!below) continue;
        if (first < 0) first = k;
        if (k * o.step_mm > R + 6.0) break;
        double si = 0, ni = 0, so = 0, no = 0;
        for (int m = std::max(0, k - k_step); m < k; ++m) if (std::isfinite(p[m])) { si += p[m]; ++ni; }
        for (int m = k; m < std::min(samples, k + k_step); ++m) if (std::isfinite(p[m])) { so += p[m]; ++no; }
        const double step = (ni ? si / ni : half) - (no ? so / no : half);
        if (step > best_step) { best_step = step; edge = k; }
      }
      if (edge < 0) edge = first;
      if (edge < 0) { ++no_edge; continue; }
      double t_edge = edge * o.step_mm;
      if (std::isfinite(p[edge - 1]) && p[edge - 1] > p[edge])
        t_edge = (edge - 1 + std::clamp((p[edge - 1] - half) / (p[edge - 1] - p[edge]), 0.0, 1.0)) * o.step_mm;
      // Border echo: a local maximum inside the crossing, well above the interior.
      const int lo = std::max(1, edge - k_crest);
      int crest = -1;
      for (int k = lo + 1; k < edge; ++k)
        if (std::isfinite(p[k]) && (crest < 0 || p[k] > p[crest])) crest = k;
      if (crest > lo && std::isfinite(p[crest - 1]) && std::isfinite(p[crest + 1]) && p[crest] >= p[crest - 1] &&
          p[crest] >= p[crest + 1] && p[crest] - inside >= o.border_echo_fraction * (inside - around_here)) {
        const double den = p[crest - 1] - 2 * p[crest] + p[crest + 1];
        const double shift = den < 0 ? std::clamp(0.5 * (p[crest - 1] - p[crest + 1]) / den, -0.5, 0.5) : 0.0;
        radius[static_cast<std::size_t>(i)] = (crest + shift) * o.step_mm;
        ++echo_rays;
      } else {
        radius[static_cast<std::size_t>(i)] = t_edge;
      }
    }
    if (2 * no_edge > n) return result;
    // Median over the pooling cone (rays without an edge take their neighbours').
    std::vector<double> filtered(static_cast<std::size_t>(n));
    std::vector<double> nb;
    for (int i = 0; i < n; ++i) {
      nb.clear();
      for (int j : pool[static_cast<std::size_t>(i)]) nb.push_back(radius[static_cast<std::size_t>(j)]);
      filtered[static_cast<std::size_t>(i)] = median_of(nb);
    }
    {  // a cone with no edge at all: the nearest ray's radius
      for (int i = 0; i < n; ++i) {
        if (std::isfinite(filtered[static_cast<std::size_t>(i)])) continue;
        double best = -2;
        for (int j = 0; j < n; ++j) {
          const double d = u[static_cast<std::size_t>(i)].dot(u[static_cast<std::size_t>(j)]);
          if (std::isfinite(radius[static_cast<std::size_t>(j)]) && d > best) { best = d; filtered[static_cast<std::size_t>(i)] = radius[static_cast<std::size_t>(j)]; }
        }
      }
    }
    double r_min = 1e300, r_max = 0, r_sum = 0;
    for (double r : filtered) { r_min = std::min(r_min, r); r_max = std::max(r_max, r); r_sum += r; }
    // The mask: every voxel of the box within the interpolated radius of its direction.
    std::vector<std::uint8_t> refined(mask->size(), 0);
    for (int z = box[4]; z <= box[5]; ++z)
      for (int y = box[2]; y <= box[3]; ++y)
        for (int x = box[0]; x <= box[1]; ++x) {
          const Eigen::Vector3d d = point_of(x, y, z) - c;
          const double r = d.norm();
          if (r > r_max) continue;
          bool in = r <= r_min;
          if (!in) {
            const Eigen::Vector3d w = d / r;
            double sw = 0, sr = 0, best = -2, best_r = 0;
            for (int j = 0; j < n; ++j) {
              const double cj = w.dot(u[static_cast<std::size_t>(j)]);
              if (cj > best) { best = cj; best_r = filtered[static_cast<std::size_t>(j)]; }
              if (cj < cos_near) continue;
              const double wj = (cj - cos_near) * (cj - cos_near);
              sw += wj;
              sr += wj * filtered[static_cast<std::size_t>(j)];
            }
            in = r <= (sw > 0 ? sr / sw : best_r);
          }
          if (in) refined[idx(x, y, z)] = 1;
        }
    mask->swap(refined);
    result.applied = true;
    result.centre_mm = c;
    result.inside_level = bright ? inside : 255.0 - inside;
    result.outside_level = bright ? outside : 255.0 - outside;
    result.rays = n;
    result.rays_border_echo = echo_rays;
    result.rays_without_edge = no_edge;
    result.mean_radius_mm = r_sum / n;
    result.min_radius_mm = r_min;
    result.max_radius_mm = r_max;
  }
  return result;
}

}  // namespace robus::volume
