#include "volume/lesion_segmentation.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <queue>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_output.h"
#include "core/errors.h"

namespace robus::volume {

namespace {

struct Grid {
  int nx, ny, nz;
  std::size_t idx(int x, int y, int z) const { return static_cast<std::size_t>(x) + static_cast<std::size_t>(nx) * (y + static_cast<std::size_t>(ny) * z); }
};

Eigen::Vector3d point_of(const io::ImageFile& v, double i, double j, double k) {
  return v.origin + v.direction * Eigen::Vector3d(i * v.spacing[0], j * v.spacing[1], k * v.spacing[2]);
}
Eigen::Vector3d index_of(const io::ImageFile& v, const Eigen::Vector3d& p) {
  const Eigen::Vector3d a = v.direction.inverse() * (p - v.origin);
  return {a[0] / v.spacing[0], a[1] / v.spacing[1], a[2] / v.spacing[2]};
}

// Calls visit(X, Y, Z, k) for each face neighbour (X, Y, Z) of voxel (x, y, z) that lies inside
// `box` (inclusive voxel ranges x0 x1 y0 y1 z0 z1); k is the neighbour's index in the grid.
template <typename Visit>
void for_each_neighbour(const Grid& g, const std::array<int, 6>& box, int x, int y, int z, Visit&& visit) {
  static const int d6[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (const auto& d : d6) {
    const int X = x + d[0], Y = y + d[1], Z = z + d[2];
    if (X < box[0] || X > box[1] || Y < box[2] || Y > box[3] || Z < box[4] || Z > box[5]) continue;
    visit(X, Y, Z, g.idx(X, Y, Z));
  }
}

// A priority flood over the known voxels (sm >= 0) of `box`, 6-connected: Dijkstra's order with a
// bottleneck path cost, which is what both the minimax and the maximin flood below are.
//   level:    in, the levels of the `starts` voxels (-1 elsewhere); out, every voxel's final level.
//   Order:    the priority_queue comparison of (level, index) pairs: std::greater takes the lowest
//             level first (a minimax flood), std::less the highest (a maximin flood).
//   through:  through(lv, k) is the level a path reaching neighbour k from a voxel at lv offers k.
//   improves: improves(offer, current) when the offer replaces k's current level.
// A voxel is final when it is taken from the queue: offers only worsen along the order, so a
// voxel taken once is not improved again, and stale queue entries are skipped.
template <typename Order, typename Through, typename Improves>
void priority_flood(const Grid& g, const std::array<int, 6>& box, const std::vector<float>& sm,
                    const std::vector<std::size_t>& starts, Through&& through, Improves&& improves,
                    std::vector<float>* level) {
  using Item = std::pair<float, std::size_t>;
  std::priority_queue<Item, std::vector<Item>, Order> heap;
  for (const std::size_t j : starts) heap.push({(*level)[j], j});
  std::vector<std::uint8_t> done(level->size(), 0);
  const std::size_t nxy = static_cast<std::size_t>(g.nx) * g.ny;
  while (!heap.empty()) {
    const auto [lv, j] = heap.top();
    heap.pop();
    if (done[j]) continue;
    done[j] = 1;
    const int x = static_cast<int>(j % g.nx), y = static_cast<int>((j / g.nx) % g.ny), z = static_cast<int>(j / nxy);
    for_each_neighbour(g, box, x, y, z, [&, lv = lv](int, int, int, std::size_t k) {
      if (sm[k] < 0 || done[k]) return;
      const float offer = through(lv, k);
      if (improves(offer, (*level)[k])) {
        (*level)[k] = offer;
        heap.push({offer, k});
      }
    });
  }
}

// Separable Gaussian over known voxels only (normalised convolution), inside the box.
std::vector<float> smooth(const io::ImageFile& v, const Grid& g, const std::array<int, 6>& box, double sigma_mm) {
  const std::size_t n = v.voxel_count();
  std::vector<float> val(n, 0.f), w(n, 0.f);
  for (std::size_t i = 0; i < n; ++i) if (v.voxels[i]) { val[i] = v.voxels[i]; w[i] = 1.f; }
  for (int axis = 0; axis < 3; ++axis) {
    const double s = sigma_mm / v.spacing[axis];
    if (s < 0.3) continue;
    const int r = static_cast<int>(std::ceil(2.5 * s));
    std::vector<float> k(static_cast<std::size_t>(2 * r + 1));
    for (int d = -r; d <= r; ++d) k[static_cast<std::size_t>(d + r)] = static_cast<float>(std::exp(-d * d / (2 * s * s)));
    std::vector<float> nv = val, nw = w;
    for (int z = box[4]; z <= box[5]; ++z)
      for (int y = box[2]; y <= box[3]; ++y)
        for (int x = box[0]; x <= box[1]; ++x) {
          float sv = 0, sw = 0;
          for (int d = -r; d <= r; ++d) {
            int c[3] = {x, y, z};
            c[axis] += d;
            if (c[axis] < box[2 * axis] || c[axis] > box[2 * axis + 1]) continue;
            const std::size_t j = g.idx(c[0], c[1], c[2]);
            sv += k[static_cast<std::size_t>(d + r)] * val[j];
            sw += k[static_cast<std::size_t>(d + r)] * w[j];
          }
          const std::size_t i = g.idx(x, y, z);
          nv[i] = sv;
          nw[i] = sw;
        }
    val.swap(nv);
    w.swap(nw);
  }
  for (std::size_t i = 0; i < n; ++i) val[i] = (w[i] > 1e-3f && v.voxels[i]) ? val[i] / w[i] : -1.f;
  return val;
}

}  // namespace

// The segmentation proper, on a volume that is the ROI (see segment_lesion).
// The ROI's corners in mm: the given box, or a cube of roi_half_size_mm around the seed.
void roi_corners_mm(const LesionSegmentationOptions& o, Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  if (o.roi_mm) {
    *lo = {(*o.roi_mm)[0], (*o.roi_mm)[1], (*o.roi_mm)[2]};
    *hi = {(*o.roi_mm)[3], (*o.roi_mm)[4], (*o.roi_mm)[5]};
  } else {
    *lo = o.seed_mm - Eigen::Vector3d::Constant(o.roi_half_size_mm);
    *hi = o.seed_mm + Eigen::Vector3d::Constant(o.roi_half_size_mm);
  }
}

LesionSegmentation segment_in_roi(const io::ImageFile& v, const LesionSegmentationOptions& o);

nlohmann::json LesionSegmentation::to_json() const {
  return {{"imaged", imaged},
          {"voxels", voxels},
          {"mask_volume_cm3", mask_volume_cm3},
          {"bbox_volume_cm3", bbox_volume_cm3},
          {"bbox_extent_mm", {bbox_extent_mm[0], bbox_extent_mm[1], bbox_extent_mm[2]}},
          {"aabb_volume_cm3", aabb_volume_cm3},
          {"obb_volume_cm3", obb_volume_cm3},
          {"equivalent_diameter_mm", equivalent_diameter_mm},
          {"centroid_mm", {centroid_mm[0], centroid_mm[1], centroid_mm[2]}},
          {"intensity",
           {{"mean", mean_intensity},
            {"sd", sd_intensity},
            {"lower", lower},
            {"upper", upper},
            {"surrounding", surrounding_intensity},
            {"threshold", threshold}}},
          {"polarity", bright ? "bright" : "dark"},
          {"stability", stability},
          {"grown_volume_cm3", grown_volume_cm3},
          {"grown_region", grown_region},
          {"boundary", boundary.to_json()},
          {"touches_roi_boundary", touches_roi_boundary}};
}

LesionSegmentation segment_in_roi(const io::ImageFile& v, const LesionSegmentationOptions& o) {
  const Grid g{v.size[0], v.size[1], v.size[2]};
  LesionSegmentation s;
  const Eigen::Vector3d si = index_of(v, o.seed_mm);
  const int sx = static_cast<int>(std::lround(si[0])), sy = static_cast<int>(std::lround(si[1])), sz = static_cast<int>(std::lround(si[2]));
  if (sx < 0 || sy < 0 || sz < 0 || sx >= g.nx || sy >= g.ny || sz >= g.nz)
    throw UsageError("--seed " + std::to_string(o.seed_mm[0]) + "," + std::to_string(o.seed_mm[1]) + "," +
                     std::to_string(o.seed_mm[2]) + " mm lies outside the volume");
  // ROI in voxel indices (inclusive), clamped to the volume.
  Eigen::Vector3d lo_mm, hi_mm;
  roi_corners_mm(o, &lo_mm, &hi_mm);
  std::array<int, 6> box{g.nx, -1, g.ny, -1, g.nz, -1};
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d p(c & 1 ? hi_mm[0] : lo_mm[0], c & 2 ? hi_mm[1] : lo_mm[1], c & 4 ? hi_mm[2] : lo_mm[2]);
    const Eigen::Vector3d q = index_of(v, p);
    for (int a = 0; a < 3; ++a) {
      box[static_cast<std::size_t>(2 * a)] = std::min(box[static_cast<std::size_t>(2 * a)], static_cast<int>(std::floor(q[a])));
      box[static_cast<std::size_t>(2 * a + 1)] = std::max(box[static_cast<std::size_t>(2 * a + 1)], static_cast<int>(std::ceil(q[a])));
    }
  }
  const int n[3] = {g.nx, g.ny, g.nz};
  for (int a = 0; a < 3; ++a) {
    box[static_cast<std::size_t>(2 * a)] = std::max(0, box[static_cast<std::size_t>(2 * a)]);
    box[static_cast<std::size_t>(2 * a + 1)] = std::min(n[a] - 1, box[static_cast<std::size_t>(2 * a + 1)]);
  }
  if (sx < box[0] || sx > box[1] || sy < box[2] || sy > box[3] || sz < box[4] || sz > box[5])
    throw UsageError("--seed lies outside the --roi");
  const std::vector<float> sm = smooth(v, g, box, o.smoothing_sigma_mm);
  if (sm[g.idx(sx, sy, sz)] < 0) {
    if (!o.not_imaged_ok) throw UsageError("--seed lies in an empty part of the volume (no ultrasound there)");
    s.imaged = false;
    s.mask.assign(static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny) * static_cast<std::size_t>(g.nz), 0);
    s.centroid_mm = o.seed_mm;
    return s;
  }
  // Seed statistics: the mean within seed_radius_mm, against the ROI's median, decides whether
  // the lesion is brighter or darker than its surroundings.
  const Eigen::Vector3d seed_p = point_of(v, sx, sy, sz);
  // The seed's ball: the voxels within seed_radius_mm of the seed.
  const auto in_seed_ball = [&](int x, int y, int z) { return (point_of(v, x, y, z) - seed_p).norm() <= o.seed_radius_mm; };
  double seed_sum = 0;
  std::size_t seed_n = 0;
  std::vector<float> known_values;
  for (int z = box[4]; z <= box[5]; ++z)
    for (int y = box[2]; y <= box[3]; ++y)
      for (int x = box[0]; x <= box[1]; ++x) {
        const float val = sm[g.idx(x, y, z)];
        if (val < 0) continue;
        known_values.push_back(val);
        if (in_seed_ball(x, y, z)) { seed_sum += val; ++seed_n; }
      }
  const double seed_mean = seed_sum / std::max<std::size_t>(seed_n, 1);
  std::nth_element(known_values.begin(), known_values.begin() + static_cast<std::ptrdiff_t>(known_values.size() / 2), known_values.end());
  const double roi_median = known_values[known_values.size() / 2];
  const bool brighter = o.polarity == LesionPolarity::kBright || (o.polarity == LesionPolarity::kAuto && seed_mean >= roi_median);
  // Work on intensities where the lesion is the bright side.
  auto level_of = [&](std::size_t j) { return brighter ? sm[j] : 255.f - sm[j]; };
  // Enclosure level from the ROI boundary (a minimax flood, as in watershed): enclosure[j] is
  // the lowest, over all paths from the boundary to j, of the brightest voxel on the path, so
  // {enclosure >= T} is every voxel walled in by voxels at least T bright -- a bright blob
  // and a bright ring with its interior (an echogenic rim) alike.
  std::vector<float> enclosure(v.voxel_count(), -1.f);
  {
    std::vector<std::size_t> faces;
    for (int z = box[4]; z <= box[5]; ++z)
      for (int y = box[2]; y <= box[3]; ++y)
        for (int x = box[0]; x <= box[1]; ++x) {
          const std::size_t j = g.idx(x, y, z);
          if (sm[j] < 0) continue;
          if (x == box[0] || x == box[1] || y == box[2] || y == box[3] || z == box[4] || z == box[5]) {
            enclosure[j] = level_of(j);
            faces.push_back(j);
          }
        }
    // Empty voxels (no ultrasound) inside the ROI neither wall in nor leak: they stay out.
    priority_flood<std::greater<std::pair<float, std::size_t>>>(
        g, box, sm, faces, [&](float lv, std::size_t k) { return std::max(lv, level_of(k)); },
        [](float offer, float current) { return current < 0 || offer < current; }, &enclosure);
  }
  // Priority flood from the seed over the enclosure levels: level[j] = the best (maximin)
  // enclosure of any path from the seed to j, so the connected region of {enclosure >= T} that
  // holds the seed is {level >= T} for every threshold T at once.
  // The flood starts at the seed voxel; if no region from there stays inside the ROI (the
  // seed fell on a shadow line or a speckle hole inside the lesion), once more from the
  // best-enclosed voxel within seed_radius_mm of the seed.
  std::size_t best_enclosed = g.idx(sx, sy, sz);
  for (int z = box[4]; z <= box[5]; ++z)
    for (int y = box[2]; y <= box[3]; ++y)
      for (int x = box[0]; x <= box[1]; ++x) {
        const std::size_t j = g.idx(x, y, z);
        if (sm[j] < 0 || !in_seed_ball(x, y, z)) continue;
        if (enclosure[j] > enclosure[best_enclosed]) best_enclosed = j;
      }
  std::vector<float> level;
  std::size_t start_voxel = 0;
  float boundary_level = -1.f;
  int best_bin = -1;
  double best_q = 1e300;
  constexpr int kBins = 1024;  // quarter grey levels over 0..256
  std::vector<std::size_t> volume_at(kBins + 2, 0);  // voxels with level >= bin/4
  for (const std::size_t s0 : {g.idx(sx, sy, sz), best_enclosed}) {
  level.assign(v.voxel_count(), -1.f);
  start_voxel = s0;
  level[s0] = enclosure[s0];
  priority_flood<std::less<std::pair<float, std::size_t>>>(
      g, box, sm, {s0}, [&](float lv, std::size_t k) { return std::min(lv, enclosure[k]); },
      [](float offer, float current) { return offer > current; }, &level);
  // Region volume as a function of the threshold, and the highest threshold at which the
  // region reaches the ROI boundary (a region that does has leaked).
  boundary_level = -1.f;
  std::vector<std::size_t> hist(kBins + 1, 0);
  for (int z = box[4]; z <= box[5]; ++z)
    for (int y = box[2]; y <= box[3]; ++y)
      for (int x = box[0]; x <= box[1]; ++x) {
        const float lv = level[g.idx(x, y, z)];
        if (lv < 0) continue;
        hist[static_cast<std::size_t>(std::clamp(static_cast<int>(lv * 4), 0, kBins))]++;
        if (x == box[0] || x == box[1] || y == box[2] || y == box[3] || z == box[4] || z == box[5]) boundary_level = std::max(boundary_level, lv);
      }
  std::fill(volume_at.begin(), volume_at.end(), 0);
  for (int b = kBins; b >= 0; --b) volume_at[static_cast<std::size_t>(b)] = volume_at[static_cast<std::size_t>(b + 1)] + hist[static_cast<std::size_t>(b)];
  // Most stable region (MSER-like): the threshold whose region changes least, relative to its
  // size, over +-delta grey levels; only regions that stay inside the ROI and have at least
  // min_voxels count. A blurred edge is steepest (the region most stable) at its midpoint.
  const double voxel_volume = v.spacing.prod();
  const std::size_t min_voxels = std::max<std::size_t>(8, static_cast<std::size_t>(o.min_volume_mm3 / voxel_volume));
  const int lo_bin = std::max(0, static_cast<int>(std::floor(boundary_level * 4)) + 1);
  const int hi_bin = std::min(kBins, static_cast<int>(level[start_voxel] * 4));
  const int delta = std::max(1, static_cast<int>(std::lround(o.stability_delta * 4)));
  best_q = 1e300;
  best_bin = -1;
  for (int b = lo_bin; b <= hi_bin; ++b) {
    const std::size_t vol = volume_at[static_cast<std::size_t>(b)];
    if (vol < min_voxels) continue;
    const std::size_t lower = volume_at[static_cast<std::size_t>(std::max(0, b - delta))];
    const std::size_t upper = volume_at[static_cast<std::size_t>(std::min(kBins + 1, b + delta))];
    const double q = double(lower - upper) / double(vol);
    if (q < best_q) { best_q = q; best_bin = b; }
  }
  if (best_bin >= 0) break;
  }
  const std::string every_threshold_leaks =
      "no region around the seed stays inside the ROI (every threshold from the seed's " +
      std::to_string(level[start_voxel]) + " down to the boundary's " + std::to_string(boundary_level) + " leaks)";
  const bool radial = o.boundary == LesionSegmentationOptions::Boundary::kRadial;
  if (best_bin < 0 && !radial)
    throw RuntimeFailure(every_threshold_leaks + ": move the seed, enlarge --roi or smooth more (--smoothing)");
  s.touches_roi_boundary = false;
  // Every threshold leaks when the lesion touches a structure as bright (or as dark) as itself
  // that reaches the ROI's side: an echogenic lesion beside a vessel, whose wall echo and
  // posterior enhancement are as bright as the lesion. The radial boundary does not need the
  // grown region (its scout casts rays from the seed, and a ray that runs on into the
  // neighbour is cut by the shape prior), so it starts from the seed's ball instead; without
  // a radial boundary the segmentation fails (below).
  s.grown_region = best_bin < 0 ? "seed ball" : "threshold";
  const float threshold = best_bin < 0 ? level[start_voxel] : best_bin / 4.0f;
  std::vector<std::uint8_t> mask(v.voxel_count(), 0);
  double in_sum = 0;
  std::size_t in_n = 0;
  for (int z = box[4]; z <= box[5]; ++z)
    for (int y = box[2]; y <= box[3]; ++y)
      for (int x = box[0]; x <= box[1]; ++x) {
        const std::size_t j = g.idx(x, y, z);
        const bool in = best_bin < 0 ? sm[j] >= 0 && in_seed_ball(x, y, z)
                                     : level[j] >= threshold;
        if (in) {
          mask[j] = 1;
          in_sum += sm[j];
          ++in_n;
        }
      }
  const double mean = in_sum / std::max<std::size_t>(in_n, 1);
  double ssd = 0;
  for (std::size_t j = 0; j < mask.size(); ++j) if (mask[j]) ssd += (sm[j] - mean) * (sm[j] - mean);
  const double sd = std::sqrt(ssd / std::max<std::size_t>(in_n, 1));
  s.threshold = brighter ? threshold : 255.0 - threshold;
  s.lower = brighter ? s.threshold : 0;
  s.upper = brighter ? 255 : s.threshold;
  s.stability = best_bin < 0 ? 0.0 : best_q;
  s.bright = brighter;
  // Surroundings: a 2-6 mm shell outside the region, for the contrast in the report.
  {
    std::vector<int> layer(v.voxel_count(), -1);
    std::deque<std::array<int, 3>> q;
    for (int z = box[4]; z <= box[5]; ++z)
      for (int y = box[2]; y <= box[3]; ++y)
        for (int x = box[0]; x <= box[1]; ++x)
          if (mask[g.idx(x, y, z)]) { layer[g.idx(x, y, z)] = 0; q.push_back({x, y, z}); }
    const double step_mm = std::min({v.spacing[0], v.spacing[1], v.spacing[2]});
    const int inner = static_cast<int>(std::ceil(o.shell_inner_mm / step_mm)), outer = static_cast<int>(std::ceil(o.shell_outer_mm / step_mm));
    double os = 0;
    std::size_t oc = 0;
    while (!q.empty()) {
      const auto [x, y, z] = q.front();
      q.pop_front();
      const int l = layer[g.idx(x, y, z)];
      if (l >= inner) {
        const float val = sm[g.idx(x, y, z)];
        if (val >= 0) { os += val; ++oc; }
      }
      if (l >= outer) continue;
      for_each_neighbour(g, box, x, y, z, [&](int X, int Y, int Z, std::size_t j) {
        if (layer[j] >= 0) return;
        layer[j] = l + 1;
        q.push_back({X, Y, Z});
      });
    }
    s.surrounding_intensity = oc ? os / oc : 0;
  }
  s.mean_intensity = mean;
  s.sd_intensity = sd;
  // Closing (dilate then erode, 6-neighbourhood, within the ROI) and enclosed-hole filling.
  auto morph = [&](bool dilate) {
    std::vector<std::uint8_t> out = mask;
    for (int z = box[4]; z <= box[5]; ++z)
      for (int y = box[2]; y <= box[3]; ++y)
        for (int x = box[0]; x <= box[1]; ++x) {
          bool any = false, all = true;
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                if (std::abs(dx) + std::abs(dy) + std::abs(dz) > 1) continue;
                const int X = x + dx, Y = y + dy, Z = z + dz;
                const bool m = X >= box[0] && X <= box[1] && Y >= box[2] && Y <= box[3] && Z >= box[4] && Z <= box[5] && mask[g.idx(X, Y, Z)];
                any |= m;
                all &= m;
              }
          out[g.idx(x, y, z)] = dilate ? any : all;
        }
    mask.swap(out);
  };
  for (int r = 0; r < o.closing_radius_voxels; ++r) morph(true);
  for (int r = 0; r < o.closing_radius_voxels; ++r) morph(false);
  {
    std::vector<std::uint8_t> outside(v.voxel_count(), 0);
    std::deque<std::array<int, 3>> q;
    for (int z = box[4]; z <= box[5]; ++z)
      for (int y = box[2]; y <= box[3]; ++y)
        for (int x = box[0]; x <= box[1]; ++x)
          if ((x == box[0] || x == box[1] || y == box[2] || y == box[3] || z == box[4] || z == box[5]) && !mask[g.idx(x, y, z)]) {
            outside[g.idx(x, y, z)] = 1;
            q.push_back({x, y, z});
          }
    while (!q.empty()) {
      const auto [x, y, z] = q.front();
      q.pop_front();
      for_each_neighbour(g, box, x, y, z, [&](int X, int Y, int Z, std::size_t j) {
        if (outside[j] || mask[j]) return;
        outside[j] = 1;
        q.push_back({X, Y, Z});
      });
    }
    for (int z = box[4]; z <= box[5]; ++z)
      for (int y = box[2]; y <= box[3]; ++y)
        for (int x = box[0]; x <= box[1]; ++x)
          if (!outside[g.idx(x, y, z)]) mask[g.idx(x, y, z)] = 1;
  }
  const double voxel_mm3 = v.spacing[0] * v.spacing[1] * v.spacing[2] * std::abs(v.direction.determinant());
  {
    std::size_t grown = 0;
    for (auto m : mask) grown += m;
    s.grown_volume_cm3 = grown * voxel_mm3 / 1000.0;
  }
  if (radial) {
    RadialBoundaryOptions radial_options = o.radial;
    radial_options.seed_radius_mm = o.seed_radius_mm;
    if (best_bin < 0) {
      // The lesion touches a neighbour of its own polarity: the shape prior on the scout and on
      // every pass, or the first fall on the neighbour's side lies beyond it.
      radial_options.limit_scout_leaks_bright = true;
      radial_options.limit_bright_leaks_last_pass_only = false;
    }
    s.boundary = refine_boundary_radially(v, brighter, box, o.seed_mm, &mask, radial_options);
    if (best_bin < 0 && !s.boundary.applied)
      throw RuntimeFailure(every_threshold_leaks +
                           " and the radial boundary found no edge on most rays from the seed: move the "
                           "seed, enlarge --roi or smooth more (--smoothing)");
  }
  // Measurements. = v.spacing[0] * v.spacing[1] * v.spacing[2] * std::abs(v.direction.determinant());
  std::vector<Eigen::Vector3d> pts;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int z = box[4]; z <= box[5]; ++z)
    for (int y = box[2]; y <= box[3]; ++y)
      for (int x = box[0]; x <= box[1]; ++x)
        if (mask[g.idx(x, y, z)]) {
          pts.push_back(point_of(v, x, y, z));
          c += pts.back();
        }
  s.voxels = pts.size();
  s.mask = std::move(mask);
  if (pts.empty()) return s;
  c /= static_cast<double>(pts.size());
  s.centroid_mm = c;
  s.mask_volume_cm3 = s.voxels * voxel_mm3 / 1000.0;
  s.equivalent_diameter_mm = std::cbrt(6.0 * s.voxels * voxel_mm3 / M_PI);
  // Boxes around voxel cubes: extents of the voxel centres plus one voxel.
  auto box_extent = [&](const Eigen::Matrix3d& axes, const Eigen::Vector3d& pad) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (const auto& p : pts) {
      const Eigen::Vector3d q = axes.transpose() * (p - c);
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    return Eigen::Vector3d(hi - lo + pad);
  };
  const Eigen::Vector3d aabb = box_extent(v.direction, v.spacing);
  s.aabb_volume_cm3 = aabb.prod() / 1000.0;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Matrix3d axes = es.eigenvectors();
  Eigen::Vector3d pad;
  for (int a = 0; a < 3; ++a) pad[a] = (v.direction.transpose() * axes.col(a)).cwiseAbs().dot(v.spacing);
  const Eigen::Vector3d obb = box_extent(axes, pad);
  s.obb_volume_cm3 = obb.prod() / 1000.0;
  if (s.obb_volume_cm3 < s.aabb_volume_cm3) {
    s.bbox_volume_cm3 = s.obb_volume_cm3;
    s.bbox_extent_mm = obb;
  } else {
    s.bbox_volume_cm3 = s.aabb_volume_cm3;
    s.bbox_extent_mm = aabb;
  }
  return s;
}

// Voxels of the ROI copy `sub` (the box `box` of `v`) at grey 0 that `coverage` says hold
// ultrasound become grey 1. Throws InputError when coverage is not on v's grid.
void mark_imaged_zeros(const io::ImageFile& v, const io::ImageFile& coverage, const std::string& coverage_path,
                       const std::array<int, 6>& box, io::ImageFile* sub) {
  const bool same_grid = coverage.size == v.size && (coverage.spacing - v.spacing).cwiseAbs().maxCoeff() < 1e-6 &&
                         (coverage.origin - v.origin).cwiseAbs().maxCoeff() < 1e-6 &&
                         (coverage.direction - v.direction).cwiseAbs().maxCoeff() < 1e-9 &&
                         coverage.voxels.size() == v.voxels.size();
  if (!same_grid)
    throw InputError(coverage_path, "the coverage mask is not on the volume's grid (size, spacing, origin and axes must be "
                                    "the volume's: compound --coverage writes it with the volume)");
  for (int z = 0; z < sub->size[2]; ++z)
    for (int y = 0; y < sub->size[1]; ++y)
      for (int x = 0; x < sub->size[0]; ++x) {
        std::uint8_t& val = sub->voxels[static_cast<std::size_t>(x) + static_cast<std::size_t>(sub->size[0]) * (y + static_cast<std::size_t>(sub->size[1]) * z)];
        const std::size_t src = static_cast<std::size_t>(box[0] + x) +
                                static_cast<std::size_t>(v.size[0]) * (static_cast<std::size_t>(box[2] + y) + static_cast<std::size_t>(v.size[1]) * (box[4] + z));
        if (val == 0 && coverage.voxels[src]) val = 1;
      }
}

LesionSegmentation segment_lesion(const io::ImageFile& v, const LesionSegmentationOptions& o) {
  // Work on the ROI only (a compounded abdomen is hundreds of millions of voxels).
  const Eigen::Vector3d si = index_of(v, o.seed_mm);
  for (int a = 0; a < 3; ++a)
    if (!(si[a] > -0.5 && si[a] < v.size[static_cast<std::size_t>(a)] - 0.5))
      throw UsageError("--seed " + std::to_string(o.seed_mm[0]) + "," + std::to_string(o.seed_mm[1]) + "," +
                       std::to_string(o.seed_mm[2]) + " mm lies outside the volume");
  Eigen::Vector3d lo_mm, hi_mm;
  roi_corners_mm(o, &lo_mm, &hi_mm);
  std::array<int, 6> box{v.size[0], -1, v.size[1], -1, v.size[2], -1};
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d p(c & 1 ? hi_mm[0] : lo_mm[0], c & 2 ? hi_mm[1] : lo_mm[1], c & 4 ? hi_mm[2] : lo_mm[2]);
    const Eigen::Vector3d q = index_of(v, p);
    for (int a = 0; a < 3; ++a) {
      auto& b0 = box[static_cast<std::size_t>(2 * a)];
      auto& b1 = box[static_cast<std::size_t>(2 * a + 1)];
      b0 = std::min(b0, static_cast<int>(std::floor(q[a])));
      b1 = std::max(b1, static_cast<int>(std::ceil(q[a])));
    }
  }
  for (int a = 0; a < 3; ++a) {
    box[static_cast<std::size_t>(2 * a)] = std::max(0, box[static_cast<std::size_t>(2 * a)]);
    box[static_cast<std::size_t>(2 * a + 1)] = std::min(v.size[static_cast<std::size_t>(a)] - 1, box[static_cast<std::size_t>(2 * a + 1)]);
    if (box[static_cast<std::size_t>(2 * a)] > box[static_cast<std::size_t>(2 * a + 1)]) throw UsageError("--roi does not overlap the volume");
  }
  for (int a = 0; a < 3; ++a) {
    const long si_a = std::lround(si[a]);
    if (si_a < box[static_cast<std::size_t>(2 * a)] || si_a > box[static_cast<std::size_t>(2 * a + 1)])
      throw UsageError("--seed lies outside the --roi");
  }
  io::ImageFile sub;
  sub.size = {box[1] - box[0] + 1, box[3] - box[2] + 1, box[5] - box[4] + 1};
  sub.spacing = v.spacing;
  sub.direction = v.direction;
  sub.origin = point_of(v, box[0], box[2], box[4]);
  sub.voxels.resize(sub.voxel_count());
  for (int z = 0; z < sub.size[2]; ++z)
    for (int y = 0; y < sub.size[1]; ++y) {
      const std::size_t src = static_cast<std::size_t>(box[0]) + static_cast<std::size_t>(v.size[0]) * (static_cast<std::size_t>(box[2] + y) + static_cast<std::size_t>(v.size[1]) * (box[4] + z));
      std::copy_n(v.voxels.begin() + static_cast<std::ptrdiff_t>(src), sub.size[0],
                  sub.voxels.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(sub.size[0]) * (y + static_cast<std::size_t>(sub.size[1]) * z)));
    }
  if (o.coverage) mark_imaged_zeros(v, *o.coverage, o.coverage_path, box, &sub);
  LesionSegmentation s = segment_in_roi(sub, o);
  s.grid = std::move(sub);
  s.grid.voxels.clear();
  s.grid.voxels.shrink_to_fit();
  return s;
}

void write_mpr_png(const std::string& path, const io::ImageFile& v, const LesionSegmentation& seg,
                   const LesionSegmentationOptions& o, bool force) {
  const Grid g{v.size[0], v.size[1], v.size[2]};
  const Eigen::Vector3d ci = index_of(v, seg.voxels ? seg.centroid_mm : o.seed_mm);
  const int c[3] = {std::clamp(static_cast<int>(std::lround(ci[0])), 0, g.nx - 1), std::clamp(static_cast<int>(std::lround(ci[1])), 0, g.ny - 1),
                    std::clamp(static_cast<int>(std::lround(ci[2])), 0, g.nz - 1)};
  // Field of view: the ROI half size around the centre, in voxels per axis.
  const double half = o.roi_half_size_mm;
  // Output pixels: at least two per voxel and panels of at least 256 pixels.
  const double px_mm = std::min(std::min({v.spacing[0], v.spacing[1], v.spacing[2]}) / 2.0, 2 * half / 256.0);
  std::vector<cv::Mat> panels;
  const char* names[3] = {"axial (z)", "coronal (y)", "sagittal (x)"};
  for (int fixed = 2; fixed >= 0; --fixed) {
    const int u = fixed == 0 ? 1 : 0, w = fixed == 2 ? 1 : 2;  // in-plane axes
    const int size_px = static_cast<int>(std::round(2 * half / px_mm));
    cv::Mat grey(size_px, size_px, CV_8UC1, cv::Scalar(0)), m(size_px, size_px, CV_8UC1, cv::Scalar(0));
    for (int r = 0; r < size_px; ++r)
      for (int q = 0; q < size_px; ++q) {
        int idx[3];
        idx[fixed] = c[fixed];
        idx[u] = c[u] + static_cast<int>(std::floor((q * px_mm - half) / v.spacing[u] + 0.5));
        idx[w] = c[w] + static_cast<int>(std::floor((r * px_mm - half) / v.spacing[w] + 0.5));
        if (idx[u] < 0 || idx[u] >= (u == 0 ? g.nx : u == 1 ? g.ny : g.nz) || idx[w] < 0 || idx[w] >= (w == 1 ? g.ny : g.nz)) continue;
        const std::size_t j = g.idx(idx[0], idx[1], idx[2]);
        grey.at<std::uint8_t>(r, q) = v.voxels[j];
        // The mask lives on the ROI grid (same spacing and axes, shifted origin).
        const Eigen::Vector3d mi = index_of(seg.grid, point_of(v, idx[0], idx[1], idx[2]));
        const int mx = static_cast<int>(std::lround(mi[0])), my = static_cast<int>(std::lround(mi[1])), mz = static_cast<int>(std::lround(mi[2]));
        if (!seg.mask.empty() && mx >= 0 && my >= 0 && mz >= 0 && mx < seg.grid.size[0] && my < seg.grid.size[1] && mz < seg.grid.size[2])
          m.at<std::uint8_t>(r, q) = seg.mask[static_cast<std::size_t>(mx) + static_cast<std::size_t>(seg.grid.size[0]) * (my + static_cast<std::size_t>(seg.grid.size[1]) * mz)] * 255;
      }
    cv::Mat colour;
    cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(m, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(colour, contours, -1, cv::Scalar(0, 0, 255), 2);
    cv::putText(colour, names[2 - fixed], cv::Point(8, 22), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 255, 255), 1);
    panels.push_back(colour);
  }
  cv::Mat row;
  cv::hconcat(panels, row);
  cv::Mat all(row.rows + 30, row.cols, CV_8UC3, cv::Scalar(0, 0, 0));
  row.copyTo(all(cv::Rect(0, 0, row.cols, row.rows)));
  char caption[200];
  std::snprintf(caption, sizeof caption, "mask %.2f cm3   min. bounding box %.2f cm3   equivalent diameter %.1f mm   centroid (%.1f, %.1f, %.1f) mm",
                seg.mask_volume_cm3, seg.bbox_volume_cm3, seg.equivalent_diameter_mm, seg.centroid_mm[0], seg.centroid_mm[1],
                seg.centroid_mm[2]);
  cv::putText(all, caption, cv::Point(8, all.rows - 10), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 255, 0), 1);
  AtomicOutput out(path, force);
  if (!cv::imwrite(out.temp_path(), all)) throw RuntimeFailure(path + ": cannot write PNG");
  out.commit();
}

}  // namespace robus::volume
