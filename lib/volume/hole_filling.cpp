#include "volume/hole_filling.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/parallel_for.h"

namespace robus::volume {

namespace {

// One direction of each of the 13 lines through a voxel.
constexpr int kSticks[13][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1},  {1, 1, 0},  {1, -1, 0}, {1, 0, 1}, {1, 0, -1},
                                {0, 1, 1}, {0, 1, -1}, {1, 1, 1}, {1, 1, -1}, {1, -1, 1}, {1, -1, -1}};

// Length of one step along each stick (voxels).
const double kStickStep[13] = {1, 1, 1, M_SQRT2, M_SQRT2, M_SQRT2, M_SQRT2, M_SQRT2, M_SQRT2,
                               1.7320508075688772, 1.7320508075688772, 1.7320508075688772, 1.7320508075688772};

struct Candidate {
  double length;
  double value;
};

}  // namespace

bool parse_hole_kernel(const std::string& name, HoleKernel* kernel) {
  std::string n = name;
  for (auto& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "stick") { *kernel = HoleKernel::kStick; return true; }
  if (n == "gaussian") { *kernel = HoleKernel::kGaussian; return true; }
  return false;
}

HoleFillingResult fill_holes(Volume* v, const HoleFillingOptions& o) {
  HoleFillingResult r;
  const int nx = v->size[0], ny = v->size[1], nz = v->size[2];
  const std::size_t sy = static_cast<std::size_t>(nx), sz = static_cast<std::size_t>(nx) * ny;
  const std::vector<std::uint8_t> src = v->voxels;
  const std::vector<std::uint16_t> acc = v->accumulation;
  for (auto a : acc) r.holes_before += a == 0;
  std::vector<std::size_t> filled_per_slab(static_cast<std::size_t>(nz), 0);
  auto known = [&](int x, int y, int z) {
    return x >= 0 && y >= 0 && z >= 0 && x < nx && y < ny && z < nz && acc[x + y * sy + z * sz] > 0;
  };
  std::array<std::ptrdiff_t, 13> offsets{};
  for (int k = 0; k < 13; ++k)
    offsets[static_cast<std::size_t>(k)] = kSticks[k][0] + kSticks[k][1] * static_cast<std::ptrdiff_t>(sy) + kSticks[k][2] * static_cast<std::ptrdiff_t>(sz);
  // Gaussian weights of the kernel cube.
  const int half = std::max(0, o.size / 2);
  std::vector<double> gw;
  double total_weight = 0;
  for (int dz = -half; dz <= half; ++dz)
    for (int dy = -half; dy <= half; ++dy)
      for (int dx = -half; dx <= half; ++dx) {
        const double w = std::exp(-(dx * dx + dy * dy + dz * dz) / (2.0 * o.stdev * o.stdev));
        gw.push_back(w);
        total_weight += w;
      }
  // Fixed z slabs, one per worker: the result does not depend on the thread count.
  parallel_parts(static_cast<std::size_t>(nz), std::max(1, o.threads), [&](std::size_t z_begin, std::size_t z_end, int) {
    const int z0 = static_cast<int>(z_begin), z1 = static_cast<int>(z_end);
    std::vector<Candidate> cands;
    for (int z = z0; z < z1; ++z)
      for (int y = 0; y < ny; ++y)
        for (int x = 0; x < nx; ++x) {
          const std::size_t idx = x + y * sy + z * sz;
          if (acc[idx] > 0) continue;
          if (o.kernel == HoleKernel::kStick) {
            cands.clear();
            const int limit = o.stick_length_limit;
            // Away from the borders every probe is in the volume: step by linear offsets.
            const bool interior = x >= limit && y >= limit && z >= limit && x < nx - limit && y < ny - limit && z < nz - limit;
            for (int k = 0; k < 13; ++k) {
              const auto& d = kSticks[k];
              int a = 0, b = 0;  // steps to the known voxel on each side
              if (interior) {
                const std::ptrdiff_t off = offsets[static_cast<std::size_t>(k)];
                const std::ptrdiff_t i0 = static_cast<std::ptrdiff_t>(idx);
                for (int st = 1; st < limit; ++st)
                  if (acc[static_cast<std::size_t>(i0 + st * off)]) { a = st; break; }
                if (!a) continue;
                for (int st = 1; st + a <= limit; ++st)
                  if (acc[static_cast<std::size_t>(i0 - st * off)]) { b = st; break; }
              } else {
                for (int st = 1; st < limit; ++st)
                  if (known(x + st * d[0], y + st * d[1], z + st * d[2])) { a = st; break; }
                if (!a) continue;
                for (int st = 1; st + a <= limit; ++st)
                  if (known(x - st * d[0], y - st * d[1], z - st * d[2])) { b = st; break; }
              }
              if (!b) continue;
              const double va = src[(x + a * d[0]) + (y + a * d[1]) * sy + (z + a * d[2]) * sz];
              const double vb = src[(x - b * d[0]) + (y - b * d[1]) * sy + (z - b * d[2]) * sz];
              // The nearer end weighs more.
              cands.push_back({(a + b) * kStickStep[k], (va * b + vb * a) / (a + b)});
            }
            if (cands.empty()) continue;
            const std::size_t use = std::min<std::size_t>(cands.size(), static_cast<std::size_t>(std::max(1, o.number_of_sticks_to_use)));
            std::partial_sort(cands.begin(), cands.begin() + static_cast<std::ptrdiff_t>(use), cands.end(),
                              [](const Candidate& p, const Candidate& q) { return p.length < q.length || (p.length == q.length && p.value < q.value); });
            double sum = 0;
            for (std::size_t k = 0; k < use; ++k) sum += cands[k].value;
            v->voxels[idx] = static_cast<std::uint8_t>(std::lround(sum / use));
          } else {
            double sw = 0, sv = 0;
            std::size_t k = 0;
            for (int dz = -half; dz <= half; ++dz)
              for (int dy = -half; dy <= half; ++dy)
                for (int dx = -half; dx <= half; ++dx, ++k)
                  if (known(x + dx, y + dy, z + dz)) {
                    sw += gw[k];
                    sv += gw[k] * src[(x + dx) + (y + dy) * sy + (z + dz) * sz];
                  }
            if (sw <= 0 || sw < o.minimum_known_ratio * total_weight) continue;
            v->voxels[idx] = static_cast<std::uint8_t>(std::lround(sv / sw));
          }
          v->accumulation[idx] = 1;
          ++filled_per_slab[static_cast<std::size_t>(z)];
        }
  });
  for (auto n : filled_per_slab) r.holes_filled += n;
  return r;
}

namespace {

// PLUS's 13 stick directions, in its order (ties between equal scores are summed in this order).
constexpr int kPlusSticks[13][3] = {{1, 0, 0}, {0, 1, 0},  {0, 0, 1},  {1, 1, 0},  {1, 0, 1},  {0, 1, 1},  {1, -1, 0},
                                    {1, 0, -1}, {0, 1, -1}, {1, 1, 1}, {-1, 1, 1}, {1, -1, 1}, {-1, -1, 1}};

struct PlusKernelWeights {
  std::vector<float> w;  // size^3, x fastest
};

PlusKernelWeights plus_weights(const PlusHoleKernel& k) {
  PlusKernelWeights out;
  const int n = k.size;
  out.w.assign(static_cast<std::size_t>(n) * n * n, 0.0f);
  const float range = static_cast<float>((n - 1) / 2.0);
  if (k.type == PlusHoleKernel::Type::kDistanceWeightInverse) {
    std::size_t i = 0;
    for (int z = 0; z < n; ++z)
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x, ++i) {
          const float dx = x - range, dy = y - range, dz = z - range;
          const float d = std::sqrt(dx * dx + dy * dy + dz * dz);
          out.w[i] = d != 0.0f ? std::fabs(1.0f / d) : 0.0f;
        }
  } else if (k.type == PlusHoleKernel::Type::kGaussian || k.type == PlusHoleKernel::Type::kGaussianAccumulation) {
    // Single-precision constants as PLUS keeps them; the exponent in double.
    const float divisor = static_cast<float>(k.stdev * k.stdev * 2.0);
    const float norm = static_cast<float>(std::pow(2 * 3.1415926535897932384626433832795, 1.5) * std::pow(k.stdev, 3));
    std::size_t i = 0;
    for (int z = 0; z < n; ++z)
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x, ++i) {
          const double e = -(std::pow(double(x) - range, 2) / divisor + std::pow(double(y) - range, 2) / divisor +
                             std::pow(double(z) - range, 2) / divisor);
          out.w[i] = static_cast<float>((1.0f / norm) * std::exp(e));
        }
  }
  return out;
}

}  // namespace

HoleFillingResult fill_holes_plus(Volume* v, const std::vector<PlusHoleKernel>& kernels, int threads) {
  HoleFillingResult r;
  const int nx = v->size[0], ny = v->size[1], nz = v->size[2];
  const std::size_t sy = static_cast<std::size_t>(nx), sz = static_cast<std::size_t>(nx) * ny;
  const std::vector<std::uint8_t> src = v->voxels;
  const std::vector<std::uint16_t> acc = v->accumulation;
  for (auto a : acc) r.holes_before += a == 0;
  std::vector<PlusKernelWeights> weights;
  for (const auto& k : kernels) weights.push_back(plus_weights(k));
  auto inside = [&](int x, int y, int z) { return x >= 0 && y >= 0 && z >= 0 && x < nx && y < ny && z < nz; };
  auto at = [&](int x, int y, int z) { return static_cast<std::size_t>(x) + y * sy + z * sz; };

  auto stick = [&](const PlusHoleKernel& k, int x, int y, int z, std::uint8_t* value) {
    const int limit = k.stick_length_limit;
    std::uint8_t values[13];
    double score[13];
    for (int s = 0; s < 13; ++s) {
      score[s] = 0.0;
      const int* d = kPlusSticks[s];
      int f = 0, b = 0;
      for (int j = 1; j + 1 <= limit; ++j) {
        const int px = x + j * d[0], py = y + j * d[1], pz = z + j * d[2];
        if (!inside(px, py, pz)) break;
        if (acc[at(px, py, pz)]) { f = j; break; }
      }
      if (!f) continue;
      for (int j = 1; j + f + 1 <= limit; ++j) {
        const int px = x - j * d[0], py = y - j * d[1], pz = z - j * d[2];
        if (!inside(px, py, pz)) break;
        if (acc[at(px, py, pz)]) { b = j; break; }
      }
      if (!b) continue;
      const double total = f + b + 1;
      const double wf = (b + 1) / total, wb = 1.0 - wf;
      values[s] = static_cast<std::uint8_t>(wb * src[at(x - b * d[0], y - b * d[1], z - b * d[2])] +
                                            wf * src[at(x + f * d[0], y + f * d[1], z + f * d[2])]);
      score[s] = 1.0 / (total * std::sqrt(double(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])));
    }
    int used = 0;
    double sum = 0, sum_w = 0;
    while (used < k.number_of_sticks_to_use) {
      double best = 0;
      for (double sc : score) best = std::max(best, sc);
      if (best == 0) break;
      for (int s = 0; s < 13; ++s)
        if (score[s] == best) {
          sum += values[s] * score[s];
          sum_w += score[s];
          ++used;
          score[s] = 0;
        }
    }
    if (sum_w == 0) return false;
    *value = static_cast<std::uint8_t>(sum / sum_w);
    return true;
  };

  auto cube = [&](const PlusHoleKernel& k, const PlusKernelWeights& kw, int x, int y, int z, std::uint8_t* value) {
    const int n = k.size, half = (n - 1) / 2;
    const double cells = double(n) * n * n;
    if (k.type == PlusHoleKernel::Type::kNearestNeighbor) {
      double sum = 0;
      int known = 0;
      for (int h = 1; h <= half && !known; ++h)
        for (int px = x - h; px <= x + h; ++px)
          for (int py = y - h; py <= y + h; ++py)
            for (int pz = z - h; pz <= z + h; ++pz)
              if (inside(px, py, pz) && acc[at(px, py, pz)]) {
                sum += src[at(px, py, pz)];
                ++known;
              }
      if (!known || !(known / cells > k.minimum_known_ratio)) return false;
      *value = static_cast<std::uint8_t>(sum / known);
      return true;
    }
    // PLUS sums x outermost, z innermost.
    double sum = 0, sum_w = 0;
    int known = 0;
    for (int px = x - half; px <= x + half; ++px)
      for (int py = y - half; py <= y + half; ++py)
        for (int pz = z - half; pz <= z + half; ++pz) {
          if (!inside(px, py, pz)) continue;
          const std::uint16_t a = acc[at(px, py, pz)];
          if (!a) continue;
          const std::size_t ki = static_cast<std::size_t>(n) * n * (pz - z + half) + static_cast<std::size_t>(n) * (py - y + half) + (px - x + half);
          const double w = k.type == PlusHoleKernel::Type::kGaussianAccumulation ? a * double(kw.w[ki]) : double(kw.w[ki]);
          sum += src[at(px, py, pz)] * w;
          sum_w += w;
          ++known;
        }
    if (sum_w == 0 || !(known / cells > k.minimum_known_ratio)) return false;
    *value = static_cast<std::uint8_t>(sum / sum_w);
    return true;
  };

  std::vector<std::size_t> filled_per_slab(static_cast<std::size_t>(nz), 0);
  parallel_parts(static_cast<std::size_t>(nz), std::max(1, threads), [&](std::size_t z_begin, std::size_t z_end, int) {
    for (int z = static_cast<int>(z_begin); z < static_cast<int>(z_end); ++z)
      for (int y = 0; y < ny; ++y)
        for (int x = 0; x < nx; ++x) {
          const std::size_t idx = at(x, y, z);
          if (acc[idx]) continue;
          std::uint8_t value = 0;
          bool ok = false;
          for (std::size_t ki = 0; ki < kernels.size() && !ok; ++ki)
            ok = kernels[ki].type == PlusHoleKernel::Type::kStick ? stick(kernels[ki], x, y, z, &value)
                                                                   : cube(kernels[ki], weights[ki], x, y, z, &value);
          if (!ok) continue;
          v->voxels[idx] = value;
          v->accumulation[idx] = 1;
          ++filled_per_slab[static_cast<std::size_t>(z)];
        }
  });
  for (auto n : filled_per_slab) r.holes_filled += n;
  return r;
}

}  // namespace robus::volume
