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

// The volume on the lesion's bright side, 0 (no ultrasound) as NaN.
struct Sampler {
  const io::ImageFile& v;
  bool bright;
  Eigen::Matrix3d to_index;  // mm offsets -> voxel indices
  Sampler(const io::ImageFile& volume, bool b) : v(volume), bright(b) {
    to_index = (volume.direction * volume.spacing.asDiagonal()).inverse();
  }
  double voxel(std::size_t i) const { return v.voxels[i] ? (bright ? v.voxels[i] : 255.0 - v.voxels[i]) : kNaN; }
  // Trilinear interpolation over the voxels with ultrasound; NaN where none of the eight has any.
  double at(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d q = to_index * (p - v.origin);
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

struct Geometry {
  const io::ImageFile& v;
  std::array<int, 6> box;
  std::vector<Eigen::Vector3d> u;
  std::vector<std::vector<int>> pool;  // rays within the pooling angle of each ray
  double cos_near;                     // rays used to interpolate a voxel's radius
  std::size_t idx(int x, int y, int z) const {
    return static_cast<std::size_t>(x) + static_cast<std::size_t>(v.size[0]) * (y + static_cast<std::size_t>(v.size[1]) * z);
  }
  Eigen::Vector3d point(int x, int y, int z) const {
    return v.origin + v.direction * Eigen::Vector3d(x * v.spacing[0], y * v.spacing[1], z * v.spacing[2]);
  }
  int rays() const { return static_cast<int>(u.size()); }
};

// Centroid and equivalent radius of a mask; false when it is empty.
bool centre_and_radius(const Geometry& g, const std::vector<std::uint8_t>& m, Eigen::Vector3d* c, double* R) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::size_t count = 0;
  for (int z = g.box[4]; z <= g.box[5]; ++z)
    for (int y = g.box[2]; y <= g.box[3]; ++y)
      for (int x = g.box[0]; x <= g.box[1]; ++x)
        if (m[g.idx(x, y, z)]) { sum += g.point(x, y, z); ++count; }
  if (count == 0) return false;
  *c = sum / static_cast<double>(count);
  *R = std::cbrt(3.0 * count * g.v.spacing.prod() * std::abs(g.v.direction.determinant()) / (4.0 * M_PI));
  return true;
}

// Profiles along every ray from `c` (raw) and their means over the pooling cones.
struct Fan {
  Eigen::Vector3d centre;
  int samples = 0;
  std::vector<double> prof, pooled;  // rays x samples
  const double* ray(int i) const { return &pooled[static_cast<std::size_t>(i) * samples]; }
};

Fan cast_rays(const Geometry& g, const Sampler& s, const Eigen::Vector3d& c, double t_max, double step) {
  Fan f;
  f.centre = c;
  f.samples = static_cast<int>(std::ceil(t_max / step)) + 1;
  const int n = g.rays(), m = f.samples;
  f.prof.resize(static_cast<std::size_t>(n) * m);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < m; ++k) f.prof[static_cast<std::size_t>(i) * m + k] = s.at(c + (k * step) * g.u[static_cast<std::size_t>(i)]);
  f.pooled.assign(static_cast<std::size_t>(n) * m, kNaN);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < m; ++k) {
      double sum = 0, cnt = 0;
      for (int j : g.pool[static_cast<std::size_t>(i)]) {
        const double p = f.prof[static_cast<std::size_t>(j) * m + k];
        if (std::isfinite(p)) { sum += p; ++cnt; }
      }
      if (cnt > 0) f.pooled[static_cast<std::size_t>(i) * m + k] = sum / cnt;
    }
  return f;
}

struct EdgeSearch {
  double inside = 0;            // interior level
  std::vector<double> outside;  // surroundings' level per ray
  double contrast = 0;          // overall interior - surroundings
  double start_mm = 0;          // edges beyond this
  double strongest_within_mm = 0;  // of the falls within this the strongest step; 0: the first fall
  // A dark lesion (the profile inverted): its border echo -- a cyst's wall -- is brighter than
  // the surroundings, so it lies beyond the fall, a trough below the surroundings' level.
  bool dark = false;
  bool calibrate_half_level = false;  // see calibrate_half_level
  bool pull_from_mean_echo = false;   // the crests moved back by pull_crests_by_mean_echo, not each by its own
};

struct Edges {
  std::vector<double> radius;      // NaN: no edge
  std::vector<std::uint8_t> echo;  // 1: the edge is a border echo's crest (else the half-level)
  int border_echo = 0, none = 0;
};

// The sample position (fractional, parabolic refinement) of the extremum at k of profile p:
// sign +1 a maximum, -1 a minimum.
double refined_extremum(const double* p, int k, double sign) {
  const double den = sign * (p[k - 1] - 2 * p[k] + p[k + 1]);
  return k + (den < 0 ? std::clamp(0.5 * sign * (p[k - 1] - p[k + 1]) / den, -0.5, 0.5) : 0.0);
}

// How far the crest of a border echo lies from the interface that causes it. The echo rides on
// the blurred step between interior and surroundings, whose slope pulls its crest toward the
// step's higher side (a bright lesion's interior, a dark lesion's surroundings) -- a pulse g of
// height A and width sigma plus a slope s peaks where A g'(u) = -s, u = s sigma^2 / A. With the
// step blurred by the same PSF, s = contrast / (sigma sqrt(2 pi)), so the pull is
// contrast sigma / (A sqrt(2 pi)), sigma from the echo's shape around its crest. `p`,
// the profile with the lesion on the bright side; `k`, the extremum's sample; `sign` +1 a crest
// (bright lesion), -1 a trough (dark lesion's wall); `mid`, the step's level halfway; the result
// in samples, >= 0, toward the lesion's centre for a bright lesion, away from it for a dark one.
double crest_pull_samples(const double* p, int k, double sign, double mid, double contrast, double step_mm) {
  // The echo's width from a Gaussian through its crest and the samples 2 either side, heights
  // above the step's midpoint (the step's slope cancels between the two sides).
  const double y0 = sign * (p[k] - mid), ym = sign * (p[k - 2] - mid), yp = sign * (p[k + 2] - mid);
  if (!(y0 > 0 && ym > 0 && yp > 0)) return 0.0;
  const double log_curvature = std::log(ym) - 2 * std::log(y0) + std::log(yp);
  if (!(log_curvature < 0)) return 0.0;
  const double sigma_mm = 2 * step_mm / std::sqrt(-log_curvature);
  return contrast * sigma_mm / (y0 * std::sqrt(2.0 * M_PI)) / step_mm;
}

// A bright lesion's border echo: the highest local maximum within k_crest samples inside the
// fall at `edge`, at least `margin` above the interior level, moved out by its pull (above) when
// `pull`, at most to the fall. NaN: none.
double echo_inside(const double* p, int edge, int k_crest, double inside, double around, double margin, bool pull,
                   double step_mm) {
  const int lo = std::max(1, edge - k_crest);
  int crest = -1;
  for (int k = lo + 1; k < edge; ++k)
    if (std::isfinite(p[k]) && (crest < 0 || p[k] > p[crest])) crest = k;
  if (crest > lo && std::isfinite(p[crest - 1]) && std::isfinite(p[crest + 1]) && p[crest] >= p[crest - 1] &&
      p[crest] >= p[crest + 1] && p[crest] - inside >= margin) {
    const double shift = pull && crest >= 2 ? crest_pull_samples(p, crest, 1.0, 0.5 * (inside + around), inside - around, step_mm) : 0.0;
    return std::min(refined_extremum(p, crest, 1.0) + shift, static_cast<double>(edge));
  }
  return kNaN;
}

// A dark lesion's wall (the profile inverted: a trough): the lowest local minimum within
// k_crest samples beyond the fall at `edge`, at least `margin` below the surroundings' level
// `around`, moved in by its pull (above) when `pull`, not inside the fall. NaN: none.
double wall_beyond(const double* p, int m, int edge, int k_crest, double inside, double around, double margin,
                   bool pull, double step_mm) {
  const int hi = std::min(m - 2, edge + k_crest);
  int trough = -1;
  for (int k = edge; k <= hi; ++k)
    if (std::isfinite(p[k]) && (trough < 0 || p[k] < p[trough])) trough = k;
  if (trough >= edge && trough < hi && std::isfinite(p[trough - 1]) && std::isfinite(p[trough + 1]) &&
      p[trough] <= p[trough - 1] && p[trough] <= p[trough + 1] && around - p[trough] >= margin) {
    const double shift = pull && trough >= 2 && trough + 2 < m ? crest_pull_samples(p, trough, -1.0, 0.5 * (inside + around), inside - around, step_mm) : 0.0;
    return std::max(refined_extremum(p, trough, -1.0) - shift, static_cast<double>(edge));
  }
  return kNaN;
}

// The pull of a bright lesion's border echo (crest_pull_samples) is a property of the imaging --
// the PSF and the echo's height against the step under it, the same all round the lesion, like
// the half-level's bias -- but one ray's profile measures it badly: its crest is the highest
// sample of a pooled profile that still holds speckle, too high and too narrow, and the pull
// (1/height) comes out 0.05-0.1 mm too large: every generated echogenic lesion +3..+8 % once its
// rays without an echo follow the echo rays (regularise). The echo rays' profiles aligned on
// their crests and averaged are the lesion's echo with the speckle averaged out, and the step
// under it is read off the same mean profile, `levels_mm` either side of the crest: the levels
// deep inside and far outside are not that step's -- MAX compounding raises an echogenic
// interior more than the liver around it (the freehand exam: 30.5 grey levels between them,
// 19.2 across the echo; with MEAN 20.6 and 16.8), which made the pull 0.31 mm there against
// 0.23 mm from the same frames compounded with MEAN. Every crest is moved back by the mean
// echo's pull, at most to its ray's half-level crossing. `half_level`: each ray's crossing (mm);
// `edges`: the crests (mm, as found), moved.
void pull_crests_by_mean_echo(const Fan& f, const EdgeSearch& e, const std::vector<double>& half_level,
                              double levels_mm, double step_mm, Edges* edges) {
  const int half_width = std::max(3, static_cast<int>(std::lround(levels_mm / step_mm)));  // crest_pull_samples reads 2
  std::vector<double> mean(2 * half_width + 1, 0.0), y(mean.size());
  int used = 0;
  for (std::size_t i = 0; i < edges->radius.size(); ++i) {
    if (!edges->echo[i]) continue;
    const double* p = f.ray(static_cast<int>(i));
    const double crest = edges->radius[i] / step_mm, mid = 0.5 * (e.inside + e.outside[i]);
    const int k0 = static_cast<int>(std::floor(crest));
    if (k0 - half_width < 0 || k0 + half_width + 1 >= f.samples) continue;
    const double frac = crest - k0;
    bool finite = true;
    for (int k = -half_width; k <= half_width && finite; ++k) {
      const double a = p[k0 + k], b = p[k0 + k + 1];
      finite = std::isfinite(a) && std::isfinite(b);
      // The height above the step's midpoint, interpolated at the crest's offset.
      y[static_cast<std::size_t>(k + half_width)] = (1 - frac) * a + frac * b - mid;
    }
    if (!finite) continue;
    for (std::size_t k = 0; k < y.size(); ++k) mean[k] += y[k];
    ++used;
  }
  if (used == 0) return;
  for (double& v : mean) v /= used;
  const double step_contrast = mean.front() - mean.back();
  if (!(step_contrast > 0)) return;
  const double pull_mm = crest_pull_samples(mean.data(), half_width, 1.0, 0.0, step_contrast, step_mm) * step_mm;
  for (std::size_t i = 0; i < edges->radius.size(); ++i)
    if (edges->echo[i]) edges->radius[i] = std::min(edges->radius[i] + pull_mm, half_level[i]);
}

// The half-level crossing lies off the interface by the same distance on every ray of a lesion
// (the blur and the levels are the same; outside a bright lesion, inside a dark one: log
// compression and the border echo's own fall). The rays on a border echo measure that distance
// (their crossing minus their crest); the rays without one get their crossing minus its median.
// `half_level`: each ray's crossing (NaN: no edge); `edges`: radii and echo flags, updated.
// Only when at least `min_share` of the rays with an edge are on a border echo: a few crests are
// as likely bright speckle on a plain edge, whose half-level is right.
void calibrate_half_level(const std::vector<double>& half_level, double min_share, Edges* edges) {
  std::vector<double> offset;
  for (std::size_t i = 0; i < half_level.size(); ++i)
    if (edges->echo[i]) offset.push_back(half_level[i] - edges->radius[i]);
  const double with_edge = static_cast<double>(half_level.size()) - edges->none;
  if (offset.empty() || offset.size() < min_share * with_edge) return;
  const double bias = median_of(offset);
  for (std::size_t i = 0; i < half_level.size(); ++i)
    if (!edges->echo[i] && std::isfinite(half_level[i])) edges->radius[i] = half_level[i] - bias;
}

Edges find_edges(const Fan& f, const EdgeSearch& e, const RadialBoundaryOptions& o) {
  const int n = static_cast<int>(e.outside.size()), m = f.samples;
  const int k_start = std::max(1, static_cast<int>(std::ceil(e.start_mm / o.step_mm)));
  const int k_below = std::max(1, static_cast<int>(std::lround(o.below_mm / o.step_mm)));
  const int k_crest = std::max(1, static_cast<int>(std::lround((e.dark ? o.crest_search_mm : o.echo_search_mm) / o.step_mm)));
  const int k_step = std::max(1, static_cast<int>(std::lround(o.step_scale_mm / o.step_mm)));
  Edges r;
  r.radius.assign(static_cast<std::size_t>(n), kNaN);
  r.echo.assign(static_cast<std::size_t>(n), 0);
  std::vector<double> half_level(static_cast<std::size_t>(n), kNaN);
  for (int i = 0; i < n; ++i) {
    const double* p = f.ray(i);
    const double around = e.outside[static_cast<std::size_t>(i)];
    if (!(e.inside - around >= o.min_contrast_fraction * e.contrast)) { ++r.none; continue; }
    const double half = 0.5 * (e.inside + around);
    // Candidates: every start of a run below the half-level at least below_mm long.
    int edge = -1, first = -1;
    double best_step = -1e300;
    for (int k = k_start; k + k_below <= m; ++k) {
      if (std::isfinite(p[k - 1]) && p[k - 1] < half) continue;  // not the start of a run
      bool below = true;
      for (int j = k; j < k + k_below && below; ++j) below = std::isfinite(p[j]) && p[j] < half;
      if (!below) continue;
      if (first < 0) first = k;
      if (e.strongest_within_mm <= 0 || k * o.step_mm > e.strongest_within_mm) break;
      double si = 0, ni = 0, so = 0, no = 0;
      for (int j = std::max(0, k - k_step); j < k; ++j) if (std::isfinite(p[j])) { si += p[j]; ++ni; }
      for (int j = k; j < std::min(m, k + k_step); ++j) if (std::isfinite(p[j])) { so += p[j]; ++no; }
      const double step = (ni ? si / ni : half) - (no ? so / no : half);
      if (step > best_step) { best_step = step; edge = k; }
    }
    if (edge < 0) edge = first;
    if (edge < 0) { ++r.none; continue; }
    double t_edge = edge * o.step_mm;
    if (std::isfinite(p[edge - 1]) && p[edge - 1] > p[edge])
      t_edge = (edge - 1 + std::clamp((p[edge - 1] - half) / (p[edge - 1] - p[edge]), 0.0, 1.0)) * o.step_mm;
    const double margin = o.border_echo_fraction * (e.inside - around);
    const bool pull_per_ray = o.correct_crest_pull_bright && !e.pull_from_mean_echo;
    const double crest =
        e.dark ? wall_beyond(p, m, edge, k_crest, e.inside, around, margin, o.correct_crest_pull_dark, o.step_mm)
               : echo_inside(p, edge, k_crest, e.inside, around, margin, pull_per_ray, o.step_mm);
    if (std::isfinite(crest)) {
      r.radius[static_cast<std::size_t>(i)] = crest * o.step_mm;
      r.echo[static_cast<std::size_t>(i)] = 1;
      ++r.border_echo;
    } else {
      r.radius[static_cast<std::size_t>(i)] = t_edge;
    }
    half_level[static_cast<std::size_t>(i)] = t_edge;
  }
  if (e.pull_from_mean_echo) pull_crests_by_mean_echo(f, e, half_level, o.echo_search_mm, o.step_mm, &r);
  if (e.calibrate_half_level) calibrate_half_level(half_level, o.calibrate_min_echo_share, &r);
  return r;
}

// The shape prior: a lesion is compact, so a ray whose edge lies beyond `leak_ratio` times the
// median radius has run through a gap in the lesion's wall into a neighbour of the same
// polarity (a dark lesion into the gallbladder, which is anechoic too). Its edge is the
// outermost dip of its profile below the half-level (a thin wall, or the tissue between) between
// half and leak_ratio times the median radius; without one, the median radius.
// Returns the number of rays so limited.
int limit_leaks(const Fan& f, const EdgeSearch& e, double leak_ratio, double step_mm, Edges* edges) {
  const double r_med = median_of(edges->radius);
  if (!std::isfinite(r_med) || leak_ratio <= 1.0) return 0;
  const int k_lo = static_cast<int>(std::ceil(0.5 * r_med / step_mm));
  const int k_hi = std::min(f.samples - 2, static_cast<int>(std::floor(leak_ratio * r_med / step_mm)));
  int limited = 0;
  for (std::size_t i = 0; i < edges->radius.size(); ++i) {
    if (!(edges->radius[i] > leak_ratio * r_med)) continue;
    const double* p = f.ray(static_cast<int>(i));
    const double half = 0.5 * (e.inside + e.outside[i]);
    int dip = -1;
    for (int k = k_hi; k >= std::max(1, k_lo) && dip < 0; --k)
      if (std::isfinite(p[k]) && std::isfinite(p[k - 1]) && std::isfinite(p[k + 1]) && p[k] <= p[k - 1] && p[k] <= p[k + 1] &&
          p[k] < half)
        dip = k;
    edges->radius[i] = dip >= 0 ? refined_extremum(p, dip, -1.0) * step_mm : r_med;
    edges->echo[i] = 0;
    ++limited;
  }
  return limited;
}

// The median radius of the border-echo rays nearest to ray `i`, as many as its pooling cone
// holds (NaN when there are none).
double nearest_echo_median(const Geometry& g, const Edges& e, int i) {
  std::vector<std::pair<double, double>> by_angle;  // (-cos, radius)
  for (int j = 0; j < g.rays(); ++j)
    if (e.echo[static_cast<std::size_t>(j)])
      by_angle.push_back({-g.u[static_cast<std::size_t>(i)].dot(g.u[static_cast<std::size_t>(j)]),
                          e.radius[static_cast<std::size_t>(j)]});
  const std::size_t k = std::min(by_angle.size(), g.pool[static_cast<std::size_t>(i)].size());
  std::partial_sort(by_angle.begin(), by_angle.begin() + static_cast<std::ptrdiff_t>(k), by_angle.end());
  std::vector<double> radii;
  for (std::size_t q = 0; q < k; ++q) radii.push_back(by_angle[q].second);
  return median_of(radii);
}

// Median over each pooling cone (rays without an edge take their neighbours'; a cone without
// any, the nearest ray's). With `echo_first`, a cone holding border echoes takes the median of
// those only: the half-level is biased (outside a bright lesion, inside a dark one), the echo
// marks the interface. With `nearest_echoes` too, a cone without an echo takes the median of
// the echo rays nearest to it (when they fill at least a cone and are at least `min_share` of
// the rays with an edge -- else they are speckle crests on a plain edge): on a small echogenic lesion the
// half-level's bias depends on the side -- -0.6 to +1.6 mm on the generated 8-15 mm lesions, the
// PSF being wider across the beam than along it -- where the echo rays are within 0.3 mm, and a
// lesion is compact (docs/volume.md). Empty when more than half the rays have no edge.
std::vector<double> regularise(const Geometry& g, const Edges& e, bool echo_first, bool nearest_echoes,
                               double min_share) {
  const int n = g.rays();
  if (2 * e.none > n) return {};
  const bool from_nearest_echoes = echo_first && nearest_echoes && e.border_echo >= min_share * (n - e.none) &&
                                   static_cast<std::size_t>(e.border_echo) >= g.pool.front().size();
  std::vector<double> r(static_cast<std::size_t>(n)), nb, on_echo;
  for (int i = 0; i < n; ++i) {
    nb.clear();
    on_echo.clear();
    for (int j : g.pool[static_cast<std::size_t>(i)]) {
      nb.push_back(e.radius[static_cast<std::size_t>(j)]);
      if (e.echo[static_cast<std::size_t>(j)]) on_echo.push_back(e.radius[static_cast<std::size_t>(j)]);
    }
    if (echo_first && !on_echo.empty()) r[static_cast<std::size_t>(i)] = median_of(on_echo);
    else if (from_nearest_echoes) r[static_cast<std::size_t>(i)] = nearest_echo_median(g, e, i);
    else r[static_cast<std::size_t>(i)] = median_of(nb);
  }
  for (int i = 0; i < n; ++i) {
    if (std::isfinite(r[static_cast<std::size_t>(i)])) continue;
    double best = -2;
    for (int j = 0; j < n; ++j) {
      const double d = g.u[static_cast<std::size_t>(i)].dot(g.u[static_cast<std::size_t>(j)]);
      if (std::isfinite(e.radius[static_cast<std::size_t>(j)]) && d > best) { best = d; r[static_cast<std::size_t>(i)] = e.radius[static_cast<std::size_t>(j)]; }
    }
  }
  return r;
}

// Every voxel of the box within the interpolated radius of its direction from `c`.
std::vector<std::uint8_t> rasterise(const Geometry& g, const Eigen::Vector3d& c, const std::vector<double>& radius) {
  const double r_min = *std::min_element(radius.begin(), radius.end()), r_max = *std::max_element(radius.begin(), radius.end());
  std::vector<std::uint8_t> m(g.v.voxel_count(), 0);
  for (int z = g.box[4]; z <= g.box[5]; ++z)
    for (int y = g.box[2]; y <= g.box[3]; ++y)
      for (int x = g.box[0]; x <= g.box[1]; ++x) {
        const Eigen::Vector3d d = g.point(x, y, z) - c;
        const double r = d.norm();
        if (r > r_max) continue;
        bool in = r <= r_min;
        if (!in) {
          const Eigen::Vector3d w = d / r;
          double sw = 0, sr = 0, best = -2, best_r = 0;
          for (int j = 0; j < g.rays(); ++j) {
            const double cj = w.dot(g.u[static_cast<std::size_t>(j)]);
            if (cj > best) { best = cj; best_r = radius[static_cast<std::size_t>(j)]; }
            if (cj < g.cos_near) continue;
            const double wj = (cj - g.cos_near) * (cj - g.cos_near);
            sw += wj;
            sr += wj * radius[static_cast<std::size_t>(j)];
          }
          in = r <= (sw > 0 ? sr / sw : best_r);
        }
        if (in) m[g.idx(x, y, z)] = 1;
      }
  return m;
}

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
          {"rays_limited", rays_limited},
          {"radius_mm", {{"mean", mean_radius_mm}, {"min", min_radius_mm}, {"max", max_radius_mm}}}};
}

RadialBoundary refine_boundary_radially(const io::ImageFile& v, bool bright, const std::array<int, 6>& box,
                                        const Eigen::Vector3d& seed, std::vector<std::uint8_t>* mask,
                                        const RadialBoundaryOptions& o) {
  RadialBoundary result;
  result.method = "radial";
  const Sampler sampler(v, bright);
  const int n = std::max(12, o.directions);
  Geometry g{v, box, fibonacci_sphere(n), std::vector<std::vector<int>>(static_cast<std::size_t>(n)),
             std::cos(1.5 * std::sqrt(4.0 * M_PI / n))};
  const double cos_pool = std::cos(o.pooling_angle_deg * M_PI / 180.0);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (g.u[static_cast<std::size_t>(i)].dot(g.u[static_cast<std::size_t>(j)]) >= cos_pool) g.pool[static_cast<std::size_t>(i)].push_back(j);
  Eigen::Vector3d c;
  double R;
  if (!centre_and_radius(g, *mask, &c, &R)) return result;
  std::vector<std::uint8_t> current = *mask;
  // Scout: the grown region can be a fraction of the lesion (a stable bright core, the part on
  // the seed's side of a cut), so neither its size nor its level says much about the lesion's.
  // Edges along rays from the seed out to the ROI's corners, with the median within
  // seed_radius_mm of the seed as the interior level and the median of the rest of the ROI as
  // the surroundings' (a lesion is small against its ROI), the first fall on each ray; its
  // centre and size start the passes below.
  {
    std::vector<double> in, out;
    for (int z = box[4]; z <= box[5]; ++z)
      for (int y = box[2]; y <= box[3]; ++y)
        for (int x = box[0]; x <= box[1]; ++x) {
          const double val = sampler.voxel(g.idx(x, y, z));
          if (std::isfinite(val)) ((g.point(x, y, z) - seed).norm() <= o.seed_radius_mm ? in : out).push_back(val);
        }
    EdgeSearch e;
    e.dark = !bright;
    e.inside = median_of(in);
    const double around = median_of(out);
    e.contrast = e.inside - around;
    if (std::isfinite(e.contrast) && e.contrast > 0) {
      e.outside.assign(static_cast<std::size_t>(n), around);
      e.start_mm = 0.5 * o.seed_radius_mm;  // past a dark speckle spot or a thin cut at the seed
      double reach = 0;  // to the farthest corner of the ROI
      for (int k = 0; k < 8; ++k)
        reach = std::max(reach, (g.point(k & 1 ? box[1] : box[0], k & 2 ? box[3] : box[2], k & 4 ? box[5] : box[4]) - seed).norm());
      const Fan f = cast_rays(g, sampler, seed, reach, o.step_mm);
      Edges edges = find_edges(f, e, o);
      if (!bright || o.limit_scout_leaks_bright) limit_leaks(f, e, o.leak_ratio, o.step_mm, &edges);
      const std::vector<double> radius =
          regularise(g, edges, bright ? o.border_echo_first_bright : o.border_echo_first_dark,
                     bright && o.nearest_echoes_bright, o.nearest_echoes_min_share);
      if (!radius.empty()) {
        std::vector<std::uint8_t> scout = rasterise(g, seed, radius);
        Eigen::Vector3d sc;
        double sr;
        if (centre_and_radius(g, scout, &sc, &sr)) { current.swap(scout); c = sc; R = sr; }
      }
    }
  }
  for (int pass = 0; pass < std::max(1, o.passes); ++pass) {
    const Fan f = cast_rays(g, sampler, c, 2.0 * R + 6.0, o.step_mm);
    // Levels: the interior (20-60 % of R, every ray); the surroundings per ray (its profile
    // 2.5-6 mm beyond R), the overall surroundings from the mean profile there.
    std::vector<double> interior, around_all, local;
    EdgeSearch e;
    e.dark = !bright;
    e.outside.resize(static_cast<std::size_t>(n));
    for (int k = 0; k < f.samples; ++k) {
      const double t = k * o.step_mm;
      if (t >= 0.2 * R && t <= 0.6 * R)
        for (int i = 0; i < n; ++i) interior.push_back(f.prof[static_cast<std::size_t>(i) * f.samples + k]);
      if (t >= R + 2.5 && t <= R + 6.0) {
        double s = 0, m = 0;
        for (int i = 0; i < n; ++i) {
          const double p = f.prof[static_cast<std::size_t>(i) * f.samples + k];
          if (std::isfinite(p)) { s += p; ++m; }
        }
        if (m > 0) around_all.push_back(s / m);
      }
    }
    // Medians: dark lines or bright specks inside or around the lesion do not move them.
    e.inside = median_of(interior);
    const double outside = median_of(around_all);
    e.contrast = e.inside - outside;
    if (!std::isfinite(e.contrast) || !(e.contrast > 0)) break;
    for (int i = 0; i < n; ++i) {
      // The surroundings in this ray's direction (they differ around a lesion: another organ,
      // more or fewer views); none there: the overall level.
      local.clear();
      const double* p = f.ray(i);
      for (int k = 0; k < f.samples; ++k)
        if (k * o.step_mm >= R + 2.5 && k * o.step_mm <= R + 6.0) local.push_back(p[k]);
      const double here = median_of(local);
      e.outside[static_cast<std::size_t>(i)] = std::isfinite(here) ? here : outside;
    }
    e.start_mm = o.min_radius_fraction * R;
    e.strongest_within_mm = R + 6.0;
    e.calibrate_half_level = bright ? o.calibrate_half_level_bright : o.calibrate_half_level_dark;
    e.pull_from_mean_echo = bright && o.correct_crest_pull_bright && o.pull_by_mean_echo_bright;
    Edges edges = find_edges(f, e, o);
    const bool last = pass + 1 >= std::max(1, o.passes);
    const bool limit = !bright || last || !o.limit_bright_leaks_last_pass_only;
    const int leaks = limit ? limit_leaks(f, e, o.leak_ratio, o.step_mm, &edges) : 0;
    const std::vector<double> radius =
        regularise(g, edges, bright ? o.border_echo_first_bright : o.border_echo_first_dark,
                   bright && o.nearest_echoes_bright, o.nearest_echoes_min_share);
    if (radius.empty()) break;
    std::vector<std::uint8_t> refined = rasterise(g, c, radius);
    Eigen::Vector3d nc;
    double nr;
    if (!centre_and_radius(g, refined, &nc, &nr)) break;
    current.swap(refined);
    result.applied = true;
    result.centre_mm = c;
    result.inside_level = bright ? e.inside : 255.0 - e.inside;
    result.outside_level = bright ? outside : 255.0 - outside;
    result.rays = n;
    result.rays_border_echo = edges.border_echo;
    result.rays_without_edge = edges.none;
    result.rays_limited = leaks;
    result.min_radius_mm = *std::min_element(radius.begin(), radius.end());
    result.max_radius_mm = *std::max_element(radius.begin(), radius.end());
    double sum = 0;
    for (double r : radius) sum += r;
    result.mean_radius_mm = sum / n;
    c = nc;
    R = nr;
  }
  if (result.applied) mask->swap(current);
  return result;
}

}  // namespace robus::volume
