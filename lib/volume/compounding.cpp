#include "volume/compounding.h"

#include <immintrin.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "core/errors.h"
#include "core/parallel_for.h"

namespace robus::volume {

namespace {

constexpr int kWholePixel = 256;          // accumulation value of one whole pixel
constexpr int kAccumulationMax = 65535;   // uint16 saturation
constexpr int kAccumulationThreshold = kAccumulationMax - kWholePixel;

// PLUS's fast floor and round on x86-64: the value is first rounded to a 2^-16 grid by adding
// 1.5 * 2^36, then truncated. Kept identical so that voxel choices match PLUS's at ties.
inline int fast_floor(double x) {
  x += (103079215104.0 + 7.62939453125e-06);
  return static_cast<int>(static_cast<long long>(x) - 103079215104LL);
}
inline int fast_round(double x) {
  x += (103079215104.5 + 7.62939453125e-06);
  return static_cast<int>(static_cast<long long>(x) - 103079215104LL);
}

// floor(x / d) for x < 2^16 and 1 <= d <= 256 by multiplication (exact in that range).
struct Reciprocals {
  std::array<std::uint64_t, 257> m{};
  Reciprocals() {
    for (int d = 1; d <= 256; ++d) m[static_cast<std::size_t>(d)] = ((std::uint64_t{1} << 32) + d - 1) / d;
  }
  std::uint32_t divide(std::uint32_t x, int d) const { return static_cast<std::uint32_t>((x * m[static_cast<std::size_t>(d)]) >> 32); }
};
const Reciprocals kReciprocals;

std::atomic<bool> g_vector_instructions{true};
bool use_avx2() {
  static const bool supported = __builtin_cpu_supports("avx2");
  return supported && g_vector_instructions.load(std::memory_order_relaxed);
}

struct Slab {
  int z0, z1;  // voxel planes [z0, z1)
};

struct Context {
  const Volume* grid;             // the whole volume's geometry (sizes); positions are in its index space
  std::uint8_t* out;              // voxels of planes [z_base, ...) of that grid
  std::uint16_t* acc;             // their accumulation
  int z_base;
  int width, height;
  const CompoundOptions* o;
  int clip_x0, clip_x1, clip_y0, clip_y1;  // inclusive
  // Fan in pixel units
  bool fan;
  double fan_ox, fan_oy, fan_left, fan_right, fan_r0sq, fan_r1sq;
  bool reject;
  double reject_threshold;
  const std::uint8_t* mask;  // nullptr = every pixel
};

inline bool in_fan(const Context& c, int x, int y) {
  const double fx = x - c.fan_ox, fy = y - c.fan_oy;
  if (fy < 0 || fx / fy < c.fan_left || fx / fy > c.fan_right) return false;
  const double d2 = fx * fx + fy * fy;
  return d2 >= c.fan_r0sq && d2 <= c.fan_r1sq;
}

// Columns [lo, hi] of a row whose mapped z may touch slab planes [zlo, zhi] (inclusive);
// conservative by two pixels, exact checks follow per pixel.
inline void column_range(double mz0, double bz, double zlo, double zhi, int x0, int x1, int* lo, int* hi) {
  if (std::abs(mz0) < 1e-12) {
    if (bz < zlo - 2 || bz > zhi + 2) { *lo = 1; *hi = 0; } else { *lo = x0; *hi = x1; }
    return;
  }
  double a = (zlo - 2 - bz) / mz0, b = (zhi + 2 - bz) / mz0;
  if (a > b) std::swap(a, b);
  const double la = std::max<double>(x0, std::floor(a) - 2), hb = std::min<double>(x1, std::ceil(b) + 2);
  *lo = static_cast<int>(la);
  *hi = static_cast<int>(hb);
}

// Voxel index (or -1 outside the volume/slab) of pixels x0..x0+3 of a row, 4 at a time:
// PLUS's per-pixel arithmetic (m0 * x + b) + m3 and fast rounding, in AVX2 doubles.
__attribute__((target("avx2"))) inline void nearest_indices_avx2(int x0, int count, const double* mrow, const double* brow,
                                                                const int* n, Slab slab, int z_base, std::int32_t* out_idx) {
  const __m256d big = _mm256_set1_pd(103079215104.5), bigi = _mm256_set1_pd(103079215104.0);
  const __m256d m0 = _mm256_set1_pd(mrow[0]), m1 = _mm256_set1_pd(mrow[1]), m2 = _mm256_set1_pd(mrow[2]);
  const __m256d b0 = _mm256_set1_pd(brow[0]), b1 = _mm256_set1_pd(brow[1]), b2 = _mm256_set1_pd(brow[2]);
  const __m256d t0 = _mm256_set1_pd(brow[3]), t1 = _mm256_set1_pd(brow[4]), t2 = _mm256_set1_pd(brow[5]);
  const __m256d zero = _mm256_setzero_pd();
  const __m256d hx = _mm256_set1_pd(n[0] - 1), hy = _mm256_set1_pd(n[1] - 1);
  const __m256d zlo = _mm256_set1_pd(slab.z0), zhi = _mm256_set1_pd(slab.z1 - 1);
  const __m256d sy = _mm256_set1_pd(n[0]), sz = _mm256_set1_pd(static_cast<double>(n[0]) * n[1]);
  const __m256d step = _mm256_set_pd(3, 2, 1, 0), zb = _mm256_set1_pd(z_base);
  for (int k = 0; k < count; k += 4) {
    const __m256d xv = _mm256_add_pd(_mm256_set1_pd(x0 + k), step);
    const __m256d px = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(m0, xv), b0), t0);
    const __m256d py = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(m1, xv), b1), t1);
    const __m256d pz = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(m2, xv), b2), t2);
    const __m256d ix = _mm256_sub_pd(_mm256_floor_pd(_mm256_add_pd(px, big)), bigi);
    const __m256d iy = _mm256_sub_pd(_mm256_floor_pd(_mm256_add_pd(py, big)), bigi);
    const __m256d iz = _mm256_sub_pd(_mm256_floor_pd(_mm256_add_pd(pz, big)), bigi);
    __m256d ok = _mm256_and_pd(_mm256_cmp_pd(ix, zero, _CMP_GE_OQ), _mm256_cmp_pd(ix, hx, _CMP_LE_OQ));
    ok = _mm256_and_pd(ok, _mm256_and_pd(_mm256_cmp_pd(iy, zero, _CMP_GE_OQ), _mm256_cmp_pd(iy, hy, _CMP_LE_OQ)));
    ok = _mm256_and_pd(ok, _mm256_and_pd(_mm256_cmp_pd(iz, zlo, _CMP_GE_OQ), _mm256_cmp_pd(iz, zhi, _CMP_LE_OQ)));
    const __m256d idx = _mm256_add_pd(_mm256_add_pd(ix, _mm256_mul_pd(iy, sy)), _mm256_mul_pd(_mm256_sub_pd(iz, zb), sz));
    const __m256d sel = _mm256_blendv_pd(_mm256_set1_pd(-1.0), idx, ok);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out_idx + k), _mm256_cvtpd_epi32(sel));
  }
}

// Nearest-neighbour insertion of one frame into a slab. Consecutive pixels of a row mostly
// land in the same voxel (pixels are several times smaller than voxels), so the voxel being
// updated is kept in registers until the row moves on: the same sequence of updates as PLUS,
// without a store and reload per pixel. With AVX2 the voxel indices of a row are computed
// four pixels at a time first.
// Folds one image pixel `in` into a voxel's value `o` and accumulation `a` (PLUS's nearest
// paste): MEAN is the running average in whole-pixel weights, exact through the reciprocal
// table while the weights are whole, PLUS's recursive filter once saturated; MAX and LATEST
// keep the larger or the newest value. Shared by the vector and portable paths.
template <Compounding kMode>
inline void paste_pixel(int in, int& o, int& a) {
  if (kMode == Compounding::kMean) {
    if (a <= kAccumulationThreshold) {
      const int na = a + kWholePixel;
      if ((a & 0xff) == 0) {
        const int n = a >> 8;  // whole pixels so far
        o = static_cast<int>(kReciprocals.divide(static_cast<std::uint32_t>(in + o * n), n + 1));
      } else {
        o = (in * kWholePixel + o * a) / na;
      }
      a = na < kAccumulationMax ? na : kAccumulationMax;
    } else {
      // Saturated: PLUS's recursive filter (new pixel 255/256, old 1/256), truncated.
      o = static_cast<std::uint8_t>(0.99609375 * in + 0.00390625 * o);
    }
  } else {
    if (kMode == Compounding::kMaximum) {
      if (in > o) o = in;
    } else {
      o = in;
    }
    const int na = a + kWholePixel;
    a = na < kAccumulationMax ? na : kAccumulationMax;
  }
}

// The voxel a run of a row's pixels pastes into, held in registers until the run moves to
// another voxel (neighbouring pixels mostly land in the same one): written back then, or at
// the end of the row by flush().
struct CachedVoxel {
  static constexpr std::size_t kNone = ~std::size_t{0};
  std::uint8_t* out;
  std::uint16_t* acc;
  std::size_t index = kNone;
  int value = 0, count = 0;

  void move_to(std::size_t idx) {
    if (idx == index) return;
    flush();
    index = idx;
    value = out[idx];
    count = acc[idx];
  }
  void flush() {
    if (index == kNone) return;
    out[index] = static_cast<std::uint8_t>(value);
    acc[index] = static_cast<std::uint16_t>(count);
  }
};

template <Compounding kMode, bool kPixelChecks, bool kAvx2>
__attribute__((always_inline)) inline void insert_nearest_body(const Context& c, const FrameToInsert& f,
                                                               const Eigen::Matrix4d& m, Slab slab) {
  const Volume& v = *c.grid;
  const int nx = v.size[0], ny = v.size[1], nz = v.size[2];
  const std::size_t sy = static_cast<std::size_t>(nx), sz = static_cast<std::size_t>(nx) * ny;
  std::uint8_t* out = c.out;
  std::uint16_t* acc = c.acc;
  const int zb = c.z_base;
  const double m00 = m(0, 0), m01 = m(0, 1), m03 = m(0, 3);
  const double m10 = m(1, 0), m11 = m(1, 1), m13 = m(1, 3);
  const double m20 = m(2, 0), m21 = m(2, 1), m23 = m(2, 3);
  const bool whole = slab.z0 == 0 && slab.z1 == nz;
  std::vector<std::int32_t> row_idx(kAvx2 ? static_cast<std::size_t>(c.width + 8) : 0);
  const double mrow[3] = {m00, m10, m20};
  const int dims[3] = {nx, ny, nz};
  for (int y = c.clip_y0; y <= c.clip_y1; ++y) {
    const double by0 = m01 * y, by1 = m11 * y, by2 = m21 * y;
    int lo = c.clip_x0, hi = c.clip_x1;
    if (!whole) column_range(m20, by2 + m23, slab.z0 - 0.5, slab.z1 - 0.5, c.clip_x0, c.clip_x1, &lo, &hi);
    if (lo > hi) continue;
    if (kAvx2) {
      const double brow[6] = {by0, by1, by2, m03, m13, m23};
      nearest_indices_avx2(lo, hi - lo + 1, mrow, brow, dims, slab, zb, row_idx.data());
    }
    const std::uint8_t* row = f.pixels + static_cast<std::size_t>(y) * c.width;
    if (kAvx2 && !kPixelChecks) {
      // Runs of pixels in the same voxel: load the voxel once, fold the run, store once.
      const std::int32_t* ri = row_idx.data() - lo;
      int x = lo;
      while (x <= hi) {
        const std::int32_t k = ri[x];
        int e = x + 1;
        while (e <= hi && ri[e] == k) ++e;
        if (k >= 0) {
          const std::size_t idx = static_cast<std::size_t>(k);
          int o = out[idx], a = acc[idx];
          for (int p = x; p < e; ++p) {
            const int in = row[p];
            paste_pixel<kMode>(in, o, a);
          }
          out[idx] = static_cast<std::uint8_t>(o);
          acc[idx] = static_cast<std::uint16_t>(a);
        }
        x = e;
      }
      continue;
    }
    CachedVoxel voxel{out, acc};
    for (int x = lo; x <= hi; ++x) {
      if (kPixelChecks) {
        if (c.fan && !in_fan(c, x, y)) continue;
        if (c.mask && !c.mask[static_cast<std::size_t>(y) * c.width + x]) continue;
        if (c.reject && row[x] < c.reject_threshold) continue;
      }
      const int in = row[x];
      std::size_t idx;
      if (kAvx2) {
        const std::int32_t k = row_idx[static_cast<std::size_t>(x - lo)];
        if (k < 0) continue;
        idx = static_cast<std::size_t>(k);
      } else {
        const double px = (m00 * x + by0) + m03;
        const double py = (m10 * x + by1) + m13;
        const double pz = (m20 * x + by2) + m23;
        const int ix = fast_round(px), iy = fast_round(py), iz = fast_round(pz);
        if ((ix | (nx - 1 - ix) | iy | (ny - 1 - iy) | iz | (nz - 1 - iz)) < 0) continue;
        if (iz < slab.z0 || iz >= slab.z1) continue;
        idx = static_cast<std::size_t>(ix) + iy * sy + static_cast<std::size_t>(iz - zb) * sz;
      }
      voxel.move_to(idx);
      paste_pixel<kMode>(in, voxel.value, voxel.count);
    }
    voxel.flush();
  }
}

template <Compounding kMode, bool kPixelChecks>
void insert_nearest_mode(const Context& c, const FrameToInsert& f, const Eigen::Matrix4d& m, Slab slab) {
  insert_nearest_body<kMode, kPixelChecks, false>(c, f, m, slab);
}

template <Compounding kMode>
__attribute__((target("avx2"))) void insert_nearest_avx2(const Context& c, const FrameToInsert& f, const Eigen::Matrix4d& m,
                                                         Slab slab, bool checks) {
  if (checks) insert_nearest_body<kMode, true, true>(c, f, m, slab);
  else insert_nearest_body<kMode, false, true>(c, f, m, slab);
}

// Nearest-neighbour insertion as PLUS's optimised paths place a pixel (Optimization PARTIAL
// and FULL); the voxel updates are those of insert_nearest_body, pixel by pixel in row order.
//  - PARTIAL: doubles summed per row as (m3 + y m1) + x m0, PLUS's fast rounding;
//  - FULL: the index matrix rounded to 14-bit fixed point (to nearest, ties to even), the
//    position of pixel (x, y) the integer t + y Y + x X, and its voxel floor(p / 2^14 + 1/2).
// Integer sums wrap as 32-bit two's complement (computed unsigned, no overflow in C++).
inline std::int32_t to_fixed14(double v) { return static_cast<std::int32_t>(std::nearbyint(v * 16384.0)); }
inline std::int32_t wrap_add(std::int32_t a, std::int32_t b) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(a) + static_cast<std::uint32_t>(b));
}
inline std::int32_t wrap_mul(int a, std::int32_t b) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(a) * static_cast<std::uint32_t>(b));
}

// The columns of the index-from-image matrix PLUS's optimised paths use, in 14-bit fixed point:
// x and y (per pixel step) and the translation t.
struct FixedColumns {
  std::int32_t x[3], y[3], t[3];
};
inline FixedColumns fixed_columns(const Eigen::Matrix4d& m) {
  FixedColumns f{};
  for (int k = 0; k < 3; ++k) {
    f.x[k] = to_fixed14(m(k, 0));
    f.y[k] = to_fixed14(m(k, 1));
    f.t[k] = to_fixed14(m(k, 3));
  }
  return f;
}

template <Compounding kMode>
void insert_nearest_optimised(const Context& c, const FrameToInsert& f, const Eigen::Matrix4d& m, Slab slab) {
  const Volume& v = *c.grid;
  const int nx = v.size[0], ny = v.size[1], nz = v.size[2];
  const std::size_t sy = static_cast<std::size_t>(nx), sz = static_cast<std::size_t>(nx) * ny;
  std::uint8_t* out = c.out;
  std::uint16_t* acc = c.acc;
  const int zb = c.z_base;
  const bool full = c.o->arithmetic == PlusArithmetic::kFull;
  const FixedColumns fixed = fixed_columns(m);
  const std::int32_t* fx = fixed.x;
  const std::int32_t* fy = fixed.y;
  const std::int32_t* ft = fixed.t;
  for (int y = c.clip_y0; y <= c.clip_y1; ++y) {
    const std::uint8_t* row = f.pixels + static_cast<std::size_t>(y) * c.width;
    std::int32_t rf[3];
    double rd[3];
    for (int k = 0; k < 3; ++k) {
      rf[k] = wrap_add(ft[k], wrap_mul(y, fy[k]));
      rd[k] = m(k, 3) + y * m(k, 1);
    }
    CachedVoxel voxel{out, acc};
    for (int x = c.clip_x0; x <= c.clip_x1; ++x) {
      if (c.fan && !in_fan(c, x, y)) continue;
      if (c.mask && !c.mask[static_cast<std::size_t>(y) * c.width + x]) continue;
      if (c.reject && row[x] < c.reject_threshold) continue;
      int i[3];
      for (int k = 0; k < 3; ++k)
        i[k] = full ? static_cast<int>(wrap_add(wrap_add(rf[k], wrap_mul(x, fx[k])), 8192) >> 14)
                    : fast_round(rd[k] + x * m(k, 0));
      if ((i[0] | (nx - 1 - i[0]) | i[1] | (ny - 1 - i[1]) | i[2] | (nz - 1 - i[2])) < 0) continue;
      if (i[2] < slab.z0 || i[2] >= slab.z1) continue;
      const std::size_t idx = static_cast<std::size_t>(i[0]) + i[1] * sy + static_cast<std::size_t>(i[2] - zb) * sz;
      voxel.move_to(idx);
      paste_pixel<kMode>(row[x], voxel.value, voxel.count);
      // PLUS's optimised MAXIMUM and LATEST mark a voxel with one whole pixel, not a sum
      // (GAUSSIAN_ACCUMULATION hole filling weighs by it).
      if (kMode != Compounding::kMean) voxel.count = kWholePixel;
    }
    voxel.flush();
  }
}

void insert_nearest(const Context& c, const FrameToInsert& f, const Eigen::Matrix4d& m, Slab slab) {
  const bool checks = c.fan || c.mask || c.reject;
  if (c.o->arithmetic != PlusArithmetic::kNone) {
    switch (c.o->compounding) {
      case Compounding::kMean: return insert_nearest_optimised<Compounding::kMean>(c, f, m, slab);
      case Compounding::kMaximum: return insert_nearest_optimised<Compounding::kMaximum>(c, f, m, slab);
      case Compounding::kLatest: return insert_nearest_optimised<Compounding::kLatest>(c, f, m, slab);
    }
  }
  if (use_avx2()) {
    switch (c.o->compounding) {
      case Compounding::kMean: return insert_nearest_avx2<Compounding::kMean>(c, f, m, slab, checks);
      case Compounding::kMaximum: return insert_nearest_avx2<Compounding::kMaximum>(c, f, m, slab, checks);
      case Compounding::kLatest: return insert_nearest_avx2<Compounding::kLatest>(c, f, m, slab, checks);
    }
  }
  switch (c.o->compounding) {
    case Compounding::kMean:
      return checks ? insert_nearest_mode<Compounding::kMean, true>(c, f, m, slab)
                    : insert_nearest_mode<Compounding::kMean, false>(c, f, m, slab);
    case Compounding::kMaximum:
      return checks ? insert_nearest_mode<Compounding::kMaximum, true>(c, f, m, slab)
                    : insert_nearest_mode<Compounding::kMaximum, false>(c, f, m, slab);
    case Compounding::kLatest:
      return checks ? insert_nearest_mode<Compounding::kLatest, true>(c, f, m, slab)
                    : insert_nearest_mode<Compounding::kLatest, false>(c, f, m, slab);
  }
}

// Reverse trilinear splat of one frame into a slab. Consecutive pixels of a row mostly fall
// in the same cell of 8 voxels, so the cell's values and accumulations are kept in registers
// until the row leaves the cell: the same updates, in the same order, as PLUS.
// MEAN update of the 8 corners of a cell by one pixel of value `in` with weights w (PLUS's
// arithmetic: r = acc / 256, a = w + r, value = round((w * in + r * value) / a),
// acc = round(256 a) saturated). The corners are distinct voxels, so PLUS's last-to-first
// order does not matter; round(v) = floor(v + 1.5 * 2^36 + 0.5) - 1.5 * 2^36 is PLUS's fast
// rounding, exact in doubles.
inline void mean_corners(double* o, double* a, const double* w, const double* own, int in) {
  const double din = in;
  for (int j = 0; j < 8; ++j) {
    const double fj = w[j];
    if (fj == 0 || own[j] == 0) continue;
    const double r = a[j] * (1.0 / kWholePixel);  // exact: a power of two
    const double na = fj + r;
    o[j] = std::floor((fj * din + r * o[j]) / na + 103079215104.5) - 103079215104.0;
    const double na256 = na * kWholePixel;
    a[j] = na256 < kAccumulationMax ? std::floor(na256 + 103079215104.5) - 103079215104.0 : double(kAccumulationMax);
  }
}

__attribute__((target("avx2"))) inline void mean_corners_avx2(double* o, double* a, const double* w, const double* own,
                                                              int in) {
  const __m256d din = _mm256_set1_pd(in), inv = _mm256_set1_pd(1.0 / kWholePixel), whole = _mm256_set1_pd(kWholePixel);
  const __m256d big = _mm256_set1_pd(103079215104.5), bigi = _mm256_set1_pd(103079215104.0);
  const __m256d amax = _mm256_set1_pd(kAccumulationMax), zero = _mm256_setzero_pd();
  for (int h = 0; h < 8; h += 4) {
    const __m256d fj = _mm256_load_pd(w + h), ov = _mm256_load_pd(o + h), av = _mm256_load_pd(a + h);
    const __m256d r = _mm256_mul_pd(av, inv);
    const __m256d na = _mm256_add_pd(fj, r);
    const __m256d q = _mm256_div_pd(_mm256_add_pd(_mm256_mul_pd(fj, din), _mm256_mul_pd(r, ov)), na);
    const __m256d oq = _mm256_sub_pd(_mm256_floor_pd(_mm256_add_pd(q, big)), bigi);
    const __m256d na256 = _mm256_mul_pd(na, whole);
    const __m256d ar = _mm256_sub_pd(_mm256_floor_pd(_mm256_add_pd(na256, big)), bigi);
    const __m256d aq = _mm256_blendv_pd(amax, ar, _mm256_cmp_pd(na256, amax, _CMP_LT_OQ));
    const __m256d use = _mm256_and_pd(_mm256_cmp_pd(fj, zero, _CMP_NEQ_UQ), _mm256_cmp_pd(_mm256_load_pd(own + h), zero, _CMP_NEQ_UQ));
    _mm256_store_pd(o + h, _mm256_blendv_pd(ov, oq, use));
    _mm256_store_pd(a + h, _mm256_blendv_pd(av, aq, use));
  }
}

template <Compounding kMode, bool kPixelChecks, bool kAvx2>
__attribute__((always_inline)) inline void insert_linear_body(const Context& c, const FrameToInsert& f,
                                                              const Eigen::Matrix4d& m, Slab slab) {
  const Volume& v = *c.grid;
  const int nx = v.size[0], ny = v.size[1], nz = v.size[2];
  const std::size_t sy = static_cast<std::size_t>(nx), sz = static_cast<std::size_t>(nx) * ny;
  std::uint8_t* out = c.out;
  std::uint16_t* acc = c.acc;
  const int zb = c.z_base;
  const double m00 = m(0, 0), m01 = m(0, 1), m03 = m(0, 3);
  const double m10 = m(1, 0), m11 = m(1, 1), m13 = m(1, 3);
  const double m20 = m(2, 0), m21 = m(2, 1), m23 = m(2, 3);
  const bool whole = slab.z0 == 0 && slab.z1 == nz;
  constexpr std::size_t kNone = ~std::size_t{0};
  // PLUS's PARTIAL optimisation sums the position per row: (m3 + y m1) + x m0.
  const bool partial = c.o->arithmetic == PlusArithmetic::kPartial;
  for (int y = c.clip_y0; y <= c.clip_y1; ++y) {
    const double by0 = m01 * y, by1 = m11 * y, by2 = m21 * y;
    const double rb0 = m03 + by0, rb1 = m13 + by1, rb2 = m23 + by2;
    int lo = c.clip_x0, hi = c.clip_x1;
    if (!whole) column_range(m20, by2 + m23, slab.z0 - 1, slab.z1, c.clip_x0, c.clip_x1, &lo, &hi);
    const std::uint8_t* row = f.pixels + static_cast<std::size_t>(y) * c.width;
    // The cached cell: key = index of corner 0 and which axes have a second corner.
    std::size_t key = kNone;
    std::size_t idx[8];
    bool own[8];  // corner is a distinct voxel of this slab (loaded, updated, stored)
    // Values and accumulations as doubles (exact small integers): the 8 corner updates are
    // independent lanes that the compiler turns into vector arithmetic.
    alignas(64) double o[8], a[8], ownd[8];
    auto flush = [&] {
      if (key == kNone) return;
      for (int j = 0; j < 8; ++j)
        if (own[j]) {
          out[idx[j]] = static_cast<std::uint8_t>(static_cast<int>(o[j]));
          acc[idx[j]] = static_cast<std::uint16_t>(static_cast<int>(a[j]));
        }
    };
    for (int x = lo; x <= hi; ++x) {
      if (kPixelChecks) {
        if (c.fan && !in_fan(c, x, y)) continue;
        if (c.mask && !c.mask[static_cast<std::size_t>(y) * c.width + x]) continue;
        if (c.reject && row[x] < c.reject_threshold) continue;
      }
      const int in = row[x];
      const double px = partial ? rb0 + m00 * x : (m00 * x + by0) + m03;
      const double py = partial ? rb1 + m10 * x : (m10 * x + by1) + m13;
      const double pz = partial ? rb2 + m20 * x : (m20 * x + by2) + m23;
      const int x0 = fast_floor(px), y0 = fast_floor(py), z0 = fast_floor(pz);
      const double fx = px - x0, fy = py - y0, fz = pz - z0;
      const int ex = fx != 0, ey = fy != 0, ez = fz != 0;
      const int x1 = x0 + ex, y1 = y0 + ey, z1 = z0 + ez;
      if ((x0 | (nx - 1 - x1) | y0 | (ny - 1 - y1) | z0 | (nz - 1 - z1)) < 0) continue;
      if (z1 < slab.z0 || z0 >= slab.z1) continue;
      const std::size_t base = static_cast<std::size_t>(x0) + y0 * sy + static_cast<std::size_t>(z0 - zb) * sz;
      const std::size_t k = (base << 3) | static_cast<std::size_t>(ex << 2 | ey << 1 | ez);
      if (k != key) {
        flush();
        key = k;
        // Corner j: bit 2 = x1, bit 1 = y1, bit 0 = z1 (PLUS's corner order).
        for (int j = 0; j < 8; ++j) {
          const int dx = j >> 2 & 1, dy = j >> 1 & 1, dz = j & 1;
          const int cz = z0 + dz * ez;
          own[j] = (!dx || ex) && (!dy || ey) && (!dz || ez) && cz >= slab.z0 && cz < slab.z1;
          idx[j] = base + static_cast<std::size_t>(dx * ex) + static_cast<std::size_t>(dy * ey) * sy + static_cast<std::size_t>(dz * ez) * sz;
          ownd[j] = own[j] ? 1.0 : 0.0;
          o[j] = own[j] ? out[idx[j]] : 0.0;
          a[j] = own[j] ? acc[idx[j]] : 0.0;
        }
      }
      const double rx = 1 - fx, ry = 1 - fy, rz = 1 - fz;
      const double ryrz = ry * rz, ryfz = ry * fz, fyrz = fy * rz, fyfz = fy * fz;
      alignas(32) const double w[8] = {rx * ryrz, rx * ryfz, rx * fyrz, rx * fyfz, fx * ryrz, fx * ryfz, fx * fyrz, fx * fyfz};
      if (kMode == Compounding::kMean) {
        if (kAvx2) mean_corners_avx2(o, a, w, ownd, in);
        else mean_corners(o, a, w, ownd, in);
        continue;
      }
      // PLUS visits the corners from the last to the first.
      for (int j = 7; j >= 0; --j) {
        if (w[j] == 0 || !own[j]) continue;
        const double fj = w[j];
        double na = a[j];
        if (kMode == Compounding::kMaximum) {
          if (fj >= 0.125 && in > o[j]) {
            o[j] = in;
            na = fj * kWholePixel;
          }
        } else {
          if (fj >= 0.125) {
            o[j] = in;
            na = fj * kWholePixel;
          }
        }
        a[j] = na < kAccumulationMax ? fast_round(na) : kAccumulationMax;
      }
    }
    flush();
  }
}

// Linear insertion as PLUS's FULL optimisation splats a pixel: every quantity in 14-bit fixed
// point (integers i standing for i / 16384). The position is that of insert_nearest_optimised;
// floor splits it into a voxel and a fraction f (the low 14 bits); the weights are products of
// f and 1 - f, each product rounded to the nearest 1/16384; MEAN keeps r = acc / 256 and
// a = w + r in fixed point, the new value is the fixed-point quotient (w in + r v) / a
// (rounded to the nearest 1/16384, ties to even) rounded to a grey level, the accumulation
// 256 a rounded (65535 at most); MAXIMUM and LATEST take a pixel whose weight is at least 1/8
// and set the accumulation to 256 w. Corners are updated from the last to the first.
template <Compounding kMode>
void insert_linear_fixed(const Context& c, const FrameToInsert& f, const Eigen::Matrix4d& m, Slab slab) {
  const Volume& v = *c.grid;
  const int nx = v.size[0], ny = v.size[1], nz = v.size[2];
  const std::size_t sy = static_cast<std::size_t>(nx), sz = static_cast<std::size_t>(nx) * ny;
  std::uint8_t* out = c.out;
  std::uint16_t* acc = c.acc;
  const int zb = c.z_base;
  constexpr std::int32_t kOne = 16384, kHalf = 8192;
  constexpr std::int64_t kAccMaxFixed = std::int64_t{kAccumulationMax} << 14;
  auto mul = [](std::int32_t a, std::int32_t b) { return (a * b + kHalf) >> 14; };  // |a|, |b| <= 1
  auto round_fixed = [](std::int64_t q) { return static_cast<int>((q + kHalf) >> 14); };
  const FixedColumns fixed = fixed_columns(m);
  const std::int32_t* fx = fixed.x;
  const std::int32_t* fy = fixed.y;
  const std::int32_t* ft = fixed.t;
  for (int y = c.clip_y0; y <= c.clip_y1; ++y) {
    const std::uint8_t* row = f.pixels + static_cast<std::size_t>(y) * c.width;
    std::int32_t rf[3];
    for (int k = 0; k < 3; ++k) rf[k] = wrap_add(ft[k], wrap_mul(y, fy[k]));
    for (int x = c.clip_x0; x <= c.clip_x1; ++x) {
      if (c.fan && !in_fan(c, x, y)) continue;
      if (c.mask && !c.mask[static_cast<std::size_t>(y) * c.width + x]) continue;
      if (c.reject && row[x] < c.reject_threshold) continue;
      const int in = row[x];
      int i0[3], e[3];
      std::int32_t fr[3];
      for (int k = 0; k < 3; ++k) {
        const std::int32_t p = wrap_add(rf[k], wrap_mul(x, fx[k]));
        i0[k] = p >> 14;
        fr[k] = p - static_cast<std::int32_t>(static_cast<std::uint32_t>(i0[k]) << 14);
        e[k] = fr[k] != 0;
      }
      if ((i0[0] | (nx - 1 - i0[0] - e[0]) | i0[1] | (ny - 1 - i0[1] - e[1]) | i0[2] | (nz - 1 - i0[2] - e[2])) < 0) continue;
      if (i0[2] + e[2] < slab.z0 || i0[2] >= slab.z1) continue;
      const std::int32_t rx = kOne - fr[0], ry = kOne - fr[1], rz = kOne - fr[2];
      const std::int32_t ryrz = mul(ry, rz), ryfz = mul(ry, fr[2]), fyrz = mul(fr[1], rz), fyfz = mul(fr[1], fr[2]);
      const std::int32_t w[8] = {mul(rx, ryrz),    mul(rx, ryfz),    mul(rx, fyrz),    mul(rx, fyfz),
                                 mul(fr[0], ryrz), mul(fr[0], ryfz), mul(fr[0], fyrz), mul(fr[0], fyfz)};
      for (int j = 7; j >= 0; --j) {
        if (w[j] == 0) continue;
        const int dx = j >> 2 & 1, dy = j >> 1 & 1, dz = j & 1;
        const int cz = i0[2] + dz * e[2];
        if (cz < slab.z0 || cz >= slab.z1) continue;
        const std::size_t idx = static_cast<std::size_t>(i0[0] + dx * e[0]) + static_cast<std::size_t>(i0[1] + dy * e[1]) * sy +
                                static_cast<std::size_t>(cz - zb) * sz;
        const std::int64_t a_old = acc[idx];
        std::int64_t a = a_old << 14;
        if (kMode == Compounding::kMean) {
          const std::int64_t r = a_old * 64;  // acc / 256 in fixed point (exact)
          const std::int64_t sum = w[j] + r;
          const std::int64_t num = std::int64_t{w[j]} * in + r * out[idx];
          const std::int64_t q = static_cast<std::int64_t>(std::nearbyint(double(num) / double(sum) * 16384.0));
          out[idx] = static_cast<std::uint8_t>(round_fixed(q));
          a = sum * kWholePixel;
        } else if (w[j] >= 2048 && (kMode == Compounding::kLatest || in > out[idx])) {
          out[idx] = static_cast<std::uint8_t>(in);
          a = std::int64_t{w[j]} * kWholePixel;
        }
        acc[idx] = static_cast<std::uint16_t>(a < kAccMaxFixed ? round_fixed(a) : kAccumulationMax);
      }
    }
  }
}

template <Compounding kMode, bool kPixelChecks>
void insert_linear_mode(const Context& c, const FrameToInsert& f, const Eigen::Matrix4d& m, Slab slab) {
  insert_linear_body<kMode, kPixelChecks, false>(c, f, m, slab);
}

// The same code compiled for AVX2 (4-wide double division and rounding), chosen at run time.
__attribute__((target("avx2"))) void insert_linear_mean_avx2(const Context& c, const FrameToInsert& f,
                                                             const Eigen::Matrix4d& m, Slab slab, bool checks) {
  if (checks) insert_linear_body<Compounding::kMean, true, true>(c, f, m, slab);
  else insert_linear_body<Compounding::kMean, false, true>(c, f, m, slab);
}

void insert_linear(const Context& c, const FrameToInsert& f, const Eigen::Matrix4d& m, Slab slab) {
  if (c.o->arithmetic == PlusArithmetic::kFull) {
    switch (c.o->compounding) {
      case Compounding::kMean: return insert_linear_fixed<Compounding::kMean>(c, f, m, slab);
      case Compounding::kMaximum: return insert_linear_fixed<Compounding::kMaximum>(c, f, m, slab);
      case Compounding::kLatest: return insert_linear_fixed<Compounding::kLatest>(c, f, m, slab);
    }
  }
  const bool checks = c.fan || c.mask || c.reject;
  if (c.o->compounding == Compounding::kMean && use_avx2()) return insert_linear_mean_avx2(c, f, m, slab, checks);
  switch (c.o->compounding) {
    case Compounding::kMean:
      return checks ? insert_linear_mode<Compounding::kMean, true>(c, f, m, slab)
                    : insert_linear_mode<Compounding::kMean, false>(c, f, m, slab);
    case Compounding::kMaximum:
      return checks ? insert_linear_mode<Compounding::kMaximum, true>(c, f, m, slab)
                    : insert_linear_mode<Compounding::kMaximum, false>(c, f, m, slab);
    case Compounding::kLatest:
      return checks ? insert_linear_mode<Compounding::kLatest, true>(c, f, m, slab)
                    : insert_linear_mode<Compounding::kLatest, false>(c, f, m, slab);
  }
}

Eigen::Matrix4d index_from_image(const Volume& v, const Eigen::Matrix4d& image_to_reference) {
  Eigen::Matrix4d ts = Eigen::Matrix4d::Identity();
  for (int k = 0; k < 3; ++k) {
    ts(k, k) = v.spacing[k];
    ts(k, 3) = v.origin[k];
  }
  return Eigen::Matrix4d(ts.inverse()) * image_to_reference;
}

}  // namespace

Volume output_geometry(const std::vector<FrameToInsert>& frames, int width, int height, const CompoundOptions& o) {
  Volume v;
  v.spacing = o.spacing_mm;
  if (o.origin_mm && o.size) {
    v.origin = *o.origin_mm;
    v.size = *o.size;
    return v;
  }
  if (frames.empty()) throw RuntimeFailure("no frames with a valid pose to compound");
  double min_x = 0, max_x = width - 1, min_y = 0, max_y = height - 1;
  if (o.clip.enabled()) {
    min_x = std::max<double>(min_x, o.clip.x);
    max_x = std::min<double>(max_x, o.clip.x + o.clip.width);
    min_y = std::max<double>(min_y, o.clip.y);
    // PLUS's far row is the clip rectangle's y + height, also when that is one past the image:
    // its spine reference (clip 0,0,820,616 on 820x616 frames) has 105 slices, 104 with the
    // row clamped to the image (the N-wire reference's clip lies inside its frames).
    max_y = o.extent_rule == ExtentRule::kPlus ? double(o.clip.y + o.clip.height)
                                               : std::min<double>(max_y, o.clip.y + o.clip.height);
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector3d hi = -lo;
  for (const auto& f : frames) {
    for (double cx : {min_x, max_x})
      for (double cy : {min_y, max_y}) {
        const Eigen::Vector4d p = f.image_to_reference * Eigen::Vector4d(cx, cy, 0, 1);
        lo = lo.cwiseMin(p.head<3>());
        hi = hi.cwiseMax(p.head<3>());
      }
  }
  v.origin = lo;
  for (int k = 0; k < 3; ++k) {
    const double cells = (hi[k] - lo[k]) / v.spacing[k];
    // PLUS's reference volumes truncate the span (extent [0, int(span / spacing)]); the
    // alternative rounds up so that the far corners stay inside.
    const int last = o.extent_rule == ExtentRule::kCeil ? static_cast<int>(std::ceil(cells)) : static_cast<int>(cells);
    v.size[static_cast<std::size_t>(k)] = last + 1;
  }
  const double n = static_cast<double>(v.size[0]) * v.size[1] * v.size[2];
  if (n > 2.0e9)
    throw RuntimeFailure("the output volume would have " + std::to_string(static_cast<long long>(n)) +
                         " voxels; increase --spacing or clip the frames");
  return v;
}

namespace {

// The pixel rectangle that is inserted, inclusive: PLUS's clip extent [ceil(x), floor(x + width)]
// clamped to the image, else the whole image.
struct PixelBounds {
  int x0, x1, y0, y1;
};
PixelBounds pixel_bounds(const CompoundOptions& o, int width, int height) {
  PixelBounds b{0, width - 1, 0, height - 1};
  if (o.clip.enabled()) {
    b.x0 = std::max(0, o.clip.x);
    b.x1 = std::min(width - 1, o.clip.x + o.clip.width);
    b.y0 = std::max(0, o.clip.y);
    b.y1 = std::min(height - 1, o.clip.y + o.clip.height);
  }
  return b;
}

// Everything of a pass that does not depend on the frame: geometry, where to write, the pixel
// rectangle, fan, mask and rejection settings.
Context pass_context(const Volume& grid, int z_base, Volume* part, int width, int height, const CompoundOptions& o) {
  Context c{};
  c.grid = &grid;
  c.out = part->voxels.data();
  c.acc = part->accumulation.data();
  c.z_base = z_base;
  c.width = width;
  c.height = height;
  c.o = &o;
  const PixelBounds b = pixel_bounds(o, width, height);
  c.clip_x0 = b.x0; c.clip_x1 = b.x1; c.clip_y0 = b.y0; c.clip_y1 = b.y1;
  c.fan = o.fan.enabled();
  if (c.fan) {
    c.fan_ox = o.fan.origin_x;
    c.fan_oy = o.fan.origin_y;
    c.fan_left = std::tan(o.fan.angle_left_deg * M_PI / 180.0);
    c.fan_right = std::tan(o.fan.angle_right_deg * M_PI / 180.0);
    if (c.fan_left > c.fan_right) std::swap(c.fan_left, c.fan_right);
    c.fan_r0sq = o.fan.radius_start * o.fan.radius_start;
    c.fan_r1sq = o.fan.radius_stop * o.fan.radius_stop;
  }
  if (!o.pixel_mask.empty() && o.pixel_mask.size() != static_cast<std::size_t>(width) * height)
    throw RuntimeFailure("pixel mask size does not match the frames");
  c.mask = o.pixel_mask.empty() ? nullptr : o.pixel_mask.data();
  c.reject = std::isfinite(o.pixel_rejection_threshold);
  c.reject_threshold = o.pixel_rejection_threshold;
  return c;
}

// Planes [lo, hi] of the grid (inclusive, widened by two planes) that a frame's pixels can reach:
// the positions are affine in the pixel, so their z extremes are at the rectangle's corners.
std::pair<int, int> reachable_planes(const Eigen::Matrix4d& index_from_pixel, const PixelBounds& b) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int x : {b.x0, b.x1})
    for (int y : {b.y0, b.y1}) {
      const double z = index_from_pixel(2, 0) * x + index_from_pixel(2, 1) * y + index_from_pixel(2, 3);
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
  // Far away (where PLUS's 14-bit fixed-point positions can wrap around) every plane may be hit.
  constexpr double kFar = 100000.0;
  if (!(std::abs(lo) < kFar && std::abs(hi) < kFar)) return {std::numeric_limits<int>::min(), std::numeric_limits<int>::max()};
  return {static_cast<int>(std::floor(lo)) - 2, static_cast<int>(std::ceil(hi)) + 2};
}

}  // namespace

std::pair<int, int> frame_planes(const Volume& grid, const FrameToInsert& frame, int width, int height,
                                 const CompoundOptions& options) {
  return reachable_planes(index_from_image(grid, frame.image_to_reference), pixel_bounds(options, width, height));
}

void insert_frames(Volume* v, const std::vector<FrameToInsert>& frames, int width, int height, const CompoundOptions& o,
                   const std::function<void(std::size_t)>& progress) {
  const Volume grid = [&] {  // the geometry only (the buffers stay in *v)
    Volume g;
    g.size = v->size;
    g.origin = v->origin;
    g.spacing = v->spacing;
    return g;
  }();
  insert_frames_into_planes(grid, {0, v->size[2]}, v, frames, width, height, o, progress);
}

void insert_frames_into_planes(const Volume& grid, PlaneRange planes, Volume* part, const std::vector<FrameToInsert>& frames,
                               int width, int height, const CompoundOptions& o, const std::function<void(std::size_t)>& progress) {
  if (planes.z_begin < 0 || planes.z_end > grid.size[2] || planes.z_begin >= planes.z_end)
    throw RuntimeFailure("planes " + std::to_string(planes.z_begin) + ".." + std::to_string(planes.z_end) +
                         " do not lie in a volume of " + std::to_string(grid.size[2]) + " planes");
  const std::array<int, 3> part_size{grid.size[0], grid.size[1], planes.z_end - planes.z_begin};
  if (part->voxels.empty()) {
    part->size = part_size;
    part->spacing = grid.spacing;
    part->origin = grid.origin + Eigen::Vector3d(0, 0, planes.z_begin * grid.spacing[2]);
    part->voxels.assign(part->count(), 0);
    part->accumulation.assign(part->count(), 0);
  }
  if (part->size != part_size || part->voxels.size() != part->count() || part->accumulation.size() != part->count())
    throw RuntimeFailure("the volume part does not hold the planes it is asked to fill");
  const Context c = pass_context(grid, planes.z_begin, part, width, height, o);
  const PixelBounds bounds = pixel_bounds(o, width, height);
  std::vector<Eigen::Matrix4d> m(frames.size());
  std::vector<std::pair<int, int>> reach(frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    m[i] = index_from_image(grid, frames[i].image_to_reference);
    reach[i] = reachable_planes(m[i], bounds);
  }
  // Fixed z slabs, one per worker, each inserting every frame in order: the volume is the same at
  // any thread count. Worker 0 is the calling thread and reports progress.
  parallel_parts(static_cast<std::size_t>(part_size[2]), std::max(1, o.threads),
                 [&](std::size_t z_begin, std::size_t z_end, int worker) {
                   const Slab slab{planes.z_begin + static_cast<int>(z_begin), planes.z_begin + static_cast<int>(z_end)};
                   for (std::size_t i = 0; i < frames.size(); ++i) {
                     if (reach[i].second >= slab.z0 && reach[i].first < slab.z1) {
                       Context cf = c;
                       if (frames[i].pixel_mask) cf.mask = frames[i].pixel_mask;
                       if (o.interpolation == Interpolation::kNearest) insert_nearest(cf, frames[i], m[i], slab);
                       else insert_linear(cf, frames[i], m[i], slab);
                     }
                     if (worker == 0 && progress) progress(i + 1);
                   }
                 });
}

FrameSelection select_frames(const TrackedFrames& tracked, const std::string& image_frame,
                             const std::string& reference_frame, int skip_interval) {
  FrameSelection sel;
  bool connected = false;
  for (std::size_t i = 0; i < tracked.size(); i += static_cast<std::size_t>(std::max(1, skip_interval))) {
    bool valid = false;
    const auto m = find_transform(tracked, image_frame, reference_frame, i, &valid);
    if (m) connected = true;
    if (!m || !valid || (!tracked.image_valid.empty() && !tracked.image_valid[i])) {
      ++sel.skipped_invalid;
      continue;
    }
    if (const auto p = transform_problem(*m); !p.empty())
      throw InputError(tracked.source, "frame " + std::to_string(i) + ": " + image_frame + "To" + reference_frame + ": " + p);
    // Images still in the file (read_tracked_poses) have no pixels here: FrameImages reads them.
    sel.frames.push_back({tracked.pixels.empty() ? nullptr : tracked.frame(i), *m});
    sel.indices.push_back(i);
  }
  if (!connected) {
    std::string names;
    for (const auto& n : frame_names(tracked)) names += (names.empty() ? "" : ", ") + n;
    throw InputError(tracked.source, "no transform chain from " + image_frame + " to " + reference_frame +
                                         " (coordinate frames present: " + (names.empty() ? "none" : names) +
                                         "; is the ImageToProbe calibration missing? give --plus-config)");
  }
  return sel;
}

void count_nonzero_pixels(const std::uint8_t* frame, int width, int height, std::vector<std::uint32_t>* count) {
  const std::size_t n = static_cast<std::size_t>(width) * height;
  if (count->size() != n) count->assign(n, 0);
  std::uint32_t* c = count->data();
  for (std::size_t i = 0; i < n; ++i) c[i] += frame[i] != 0;
}

std::vector<std::uint8_t> footprint_from_counts(const std::vector<std::uint32_t>& count, std::size_t frames,
                                                double min_share) {
  std::vector<std::uint8_t> mask(count.size(), 0);
  const double need = std::max(1.0, min_share * frames);
  for (std::size_t i = 0; i < count.size(); ++i) mask[i] = count[i] >= need;
  return mask;
}

std::vector<std::uint8_t> footprint_mask(const std::vector<const std::uint8_t*>& frames, int width, int height,
                                         double min_share) {
  std::vector<std::uint32_t> count(static_cast<std::size_t>(width) * height, 0);
  for (const auto* f : frames) count_nonzero_pixels(f, width, height, &count);
  return footprint_from_counts(count, frames.size(), min_share);
}

bool frame_is_empty(const std::uint8_t* frame, int width, int height, const std::vector<std::uint8_t>& mask,
                    double min_share) {
  const std::size_t n = static_cast<std::size_t>(width) * height;
  std::size_t inside = 0, lit = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!mask.empty() && !mask[i]) continue;
    ++inside;
    lit += frame[i] != 0;
  }
  return inside == 0 || lit < min_share * inside;
}

void set_vector_instructions(bool enabled) { g_vector_instructions = enabled; }

std::vector<std::uint8_t> coverage_mask(const Volume& v) {
  std::vector<std::uint8_t> m(v.accumulation.size());
  for (std::size_t i = 0; i < m.size(); ++i) m[i] = v.accumulation[i] > 0;
  return m;
}

std::size_t filled_voxels(const Volume& v) {
  std::size_t n = 0;
  for (auto a : v.accumulation) n += a > 0;
  return n;
}

}  // namespace robus::volume
