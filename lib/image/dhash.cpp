// dHash bit-compatible with imagehash.dhash(hash_size=8) on Pillow 9.4.
//
// Pillow's resize((9, 8), LANCZOS) of an 8-bit "L" image (libImaging/Resample.c) is
// reproduced exactly:
//  * per axis, scale = in / out (the float box edges are converted to double),
//    filterscale = max(scale, 1), support = 3 * filterscale; for output i:
//    center = (i + 0.5) * scale, first = (int)(center - support + 0.5) clamped to >= 0,
//    last = (int)(center + support + 0.5) clamped to <= in, and tap x has weight
//    lanczos((x + first - center + 0.5) * (1 / filterscale)) -- a multiplication by the
//    reciprocal, not a division -- normalised by the sum of the weights (if non-zero);
//  * weights become int32 with 22 fractional bits, rounded half away from zero
//    ((int)(w * 2^22 +- 0.5)); sums start at 2^21 and the result is the arithmetic
//    shift >> 22 clamped to 0..255 (Pillow's clip8 table);
//  * the horizontal pass runs first, over only the source rows the vertical pass
//    reads, and its output is clipped to 8 bits before the vertical pass;
//  * an axis whose size does not change is not resampled at all.
//
// The horizontal pass is ~3 M multiply-adds for an 820 x 616 frame. It is vectorised
// exactly: every 22-bit coefficient k is split into hi = k >> 11 and lo = k & 2047 (both
// fit int16, k == hi * 2048 + lo), pixels are widened to int16, and
// sum(p * k) == (sum(p * hi) << 11) + sum(p * lo) is computed with int16 x int16 -> int32
// multiply-add (pmaddwd). Integer vector adds wrap, so the result is exact whenever the
// true sum fits int32, which Pillow's own int arithmetic requires anyway. The AVX2 path
// is chosen at run time (__builtin_cpu_supports); SSE2 and scalar paths give identical
// results on any other CPU.
#include "image/dhash.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "core/parallel_for.h"

#if defined(__x86_64__) || defined(__i386__)
#define ROBUS_DHASH_X86 1
#include <immintrin.h>
#endif

namespace robus::image {

namespace {

constexpr int kOutW = 9;
constexpr int kOutH = 8;
constexpr int kPrecisionBits = 22;
constexpr int kRowBuffers = 8;  // widened source rows processed together (at most)
constexpr int kPad = 32;  // taps are padded to a multiple of this (one AVX-512 vector)

double sinc(double x) {
  if (x == 0.0) return 1.0;
  x = x * M_PI;
  return std::sin(x) / x;
}

double lanczos(double x) {
  if (-3.0 <= x && x < 3.0) return sinc(x) * sinc(x / 3);
  return 0.0;
}

inline std::uint8_t clip8(std::int32_t ss) {
  std::int32_t v = ss >> kPrecisionBits;  // arithmetic shift, as in Pillow
  if (v <= 0) return 0;
  if (v >= 255) return 255;
  return static_cast<std::uint8_t>(v);
}

int round_up(int v, int m) { return (v + m - 1) / m * m; }

// ---------------------------------------------------------------------------------------
// Kernels. Every ISA computes the exact integer sum(p[i] * k[i]) over the padded taps
// (the padding coefficients are zero, the padding pixels are readable).

struct Pass {
  // Horizontal: rows [row_begin, row_begin + nrows) of src -> columns[o * cs + r].
  void (*horizontal)(const cv::Mat& src, int row_begin, int nrows, const DHasher::Axis& ax,
                     std::int16_t* rows, int row_len, std::int16_t* columns, int cs);
  // One dot product over int16 samples.
  std::int32_t (*dot)(const std::int16_t* p, const DHasher::Axis& ax, int o);
  const char* name;
};

void widen_scalar(const std::uint8_t* s, std::int16_t* d, int n) {
  for (int i = 0; i < n; ++i) d[i] = s[i];
}

std::int32_t dot_scalar(const std::int16_t* p, const DHasher::Axis& ax, int o) {
  const std::int32_t* k = ax.k.data() + ax.offset[o];
  std::int32_t ss = 0;
  for (int i = 0, n = ax.count[o]; i < n; ++i) ss += p[i] * k[i];
  return ss;
}

void horizontal_scalar(const cv::Mat& src, int row_begin, int nrows, const DHasher::Axis& ax,
                       std::int16_t* rows, int /*row_len*/, std::int16_t* columns, int cs) {
  for (int r = 0; r < nrows; ++r) {
    widen_scalar(src.ptr<std::uint8_t>(row_begin + r), rows, ax.in_size);
    for (int o = 0; o < ax.out_size; ++o) {
      columns[o * cs + r] = clip8((1 << (kPrecisionBits - 1)) + dot_scalar(rows + ax.first[o], ax, o));
    }
  }
}

#ifdef ROBUS_DHASH_X86
// SSE2 is part of the x86-64 baseline.
inline std::int32_t hsum128(__m128i v) {
  v = _mm_add_epi32(v, _mm_shuffle_epi32(v, _MM_SHUFFLE(1, 0, 3, 2)));
  v = _mm_add_epi32(v, _mm_shuffle_epi32(v, _MM_SHUFFLE(2, 3, 0, 1)));
  return _mm_cvtsi128_si32(v);
}

void widen_sse2(const std::uint8_t* s, std::int16_t* d, int n) {
  const __m128i zero = _mm_setzero_si128();
  int i = 0;
  for (; i + 16 <= n; i += 16) {
    __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(s + i));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(d + i), _mm_unpacklo_epi8(b, zero));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(d + i + 8), _mm_unpackhi_epi8(b, zero));
  }
  for (; i < n; ++i) d[i] = s[i];
}

std::int32_t dot_sse2(const std::int16_t* p, const DHasher::Axis& ax, int o) {
  const std::int16_t* h = ax.hi.data() + ax.offset[o];
  const std::int16_t* l = ax.lo.data() + ax.offset[o];
  __m128i ah = _mm_setzero_si128(), al = _mm_setzero_si128();
  for (int i = 0, n = ax.padded[o]; i < n; i += 8) {
    __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + i));
    ah = _mm_add_epi32(ah, _mm_madd_epi16(v, _mm_loadu_si128(reinterpret_cast<const __m128i*>(h + i))));
    al = _mm_add_epi32(al, _mm_madd_epi16(v, _mm_loadu_si128(reinterpret_cast<const __m128i*>(l + i))));
  }
  return hsum128(_mm_add_epi32(_mm_slli_epi32(ah, 11), al));
}

void horizontal_sse2(const cv::Mat& src, int row_begin, int nrows, const DHasher::Axis& ax,
                     std::int16_t* rows, int /*row_len*/, std::int16_t* columns, int cs) {
  for (int r = 0; r < nrows; ++r) {
    widen_sse2(src.ptr<std::uint8_t>(row_begin + r), rows, ax.in_size);
    for (int o = 0; o < ax.out_size; ++o) {
      columns[o * cs + r] = clip8((1 << (kPrecisionBits - 1)) + dot_sse2(rows + ax.first[o], ax, o));
    }
  }
}

__attribute__((target("avx2"))) void widen_avx2(const std::uint8_t* s, std::int16_t* d, int n) {
  int i = 0;
  for (; i + 16 <= n; i += 16) {
    __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(s + i));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(d + i), _mm256_cvtepu8_epi16(b));
  }
  for (; i < n; ++i) d[i] = s[i];
}

__attribute__((target("avx2"))) std::int32_t dot_avx2(const std::int16_t* p,
                                                      const DHasher::Axis& ax, int o) {
  const std::int16_t* h = ax.hi.data() + ax.offset[o];
  const std::int16_t* l = ax.lo.data() + ax.offset[o];
  __m256i ah = _mm256_setzero_si256(), al = _mm256_setzero_si256();
  for (int i = 0, n = ax.padded[o]; i < n; i += 16) {
    __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + i));
    ah = _mm256_add_epi32(ah, _mm256_madd_epi16(v, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(h + i))));
    al = _mm256_add_epi32(al, _mm256_madd_epi16(v, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(l + i))));
  }
  __m256i s = _mm256_add_epi32(_mm256_slli_epi32(ah, 11), al);
  __m128i t = _mm_add_epi32(_mm256_castsi256_si128(s), _mm256_extracti128_si256(s, 1));
  t = _mm_add_epi32(t, _mm_shuffle_epi32(t, _MM_SHUFFLE(1, 0, 3, 2)));
  t = _mm_add_epi32(t, _mm_shuffle_epi32(t, _MM_SHUFFLE(2, 3, 0, 1)));
  return _mm_cvtsi128_si32(t);
}

// R source rows at a time: every coefficient load feeds 2 * R multiply-adds.
template <int R>
__attribute__((target("avx2"))) inline void horizontal_rows_avx2(const std::int16_t* const* b,
                                                                 const DHasher::Axis& ax,
                                                                 std::int16_t* columns, int cs,
                                                                 int r, int valid) {
  for (int o = 0; o < ax.out_size; ++o) {
    const std::int16_t* h = ax.hi.data() + ax.offset[o];
    const std::int16_t* l = ax.lo.data() + ax.offset[o];
    const int first = ax.first[o];
    __m256i ah[R], al[R];
#pragma GCC unroll 8
    for (int j = 0; j < R; ++j) ah[j] = al[j] = _mm256_setzero_si256();
    for (int i = 0, n = ax.padded[o]; i < n; i += 16) {
      const __m256i ch = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(h + i));
      const __m256i cl = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(l + i));
#pragma GCC unroll 8
      for (int j = 0; j < R; ++j) {
        const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(b[j] + first + i));
        ah[j] = _mm256_add_epi32(ah[j], _mm256_madd_epi16(v, ch));
        al[j] = _mm256_add_epi32(al[j], _mm256_madd_epi16(v, cl));
      }
    }
    constexpr std::int32_t half = 1 << (kPrecisionBits - 1);
#pragma GCC unroll 8
    for (int j = 0; j < R && j < valid; ++j) {
      const __m256i s = _mm256_add_epi32(_mm256_slli_epi32(ah[j], 11), al[j]);
      __m128i t = _mm_add_epi32(_mm256_castsi256_si128(s), _mm256_extracti128_si256(s, 1));
      t = _mm_add_epi32(t, _mm_shuffle_epi32(t, _MM_SHUFFLE(1, 0, 3, 2)));
      t = _mm_add_epi32(t, _mm_shuffle_epi32(t, _MM_SHUFFLE(2, 3, 0, 1)));
      columns[o * cs + r + j] = clip8(half + _mm_cvtsi128_si32(t));
    }
  }
}

// 5 rows x (hi, lo) accumulators + 2 loaded vectors + temporaries fit the 16 ymm
// registers without spills (6 rows spill at -O3).
constexpr int kRowsAtOnceAvx2 = 5;
static_assert(kRowsAtOnceAvx2 <= kRowBuffers, "row buffers");

__attribute__((target("avx2"))) void horizontal_avx2(const cv::Mat& src, int row_begin,
                                                     int nrows, const DHasher::Axis& ax,
                                                     std::int16_t* rows, int row_len,
                                                     std::int16_t* columns, int cs) {
  constexpr int R = kRowsAtOnceAvx2;
  const std::int16_t* b[R];
  for (int j = 0; j < R; ++j) b[j] = rows + j * row_len;
  for (int r = 0; r < nrows; r += R) {
    const int valid = std::min(R, nrows - r);
    for (int j = 0; j < valid; ++j) {
      widen_avx2(src.ptr<std::uint8_t>(row_begin + r + j), rows + j * row_len, ax.in_size);
    }
    horizontal_rows_avx2<R>(b, ax, columns, cs, r, valid);
  }
}

// GCC 12's avx512fintrin.h trips -Wmaybe-uninitialized on its own _mm512_undefined_*.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#define ROBUS_AVX512_TARGET "avx2,avx512f,avx512bw,avx512vl,avx512vnni"

__attribute__((target(ROBUS_AVX512_TARGET))) std::int32_t dot_avx512(const std::int16_t* p,
                                                                     const DHasher::Axis& ax,
                                                                     int o) {
  return dot_avx2(p, ax, o);
}

// AVX-512 VNNI: vpdpwssd fuses the multiply-add and the accumulation, 32 taps a vector.
__attribute__((target(ROBUS_AVX512_TARGET))) void horizontal_avx512(
    const cv::Mat& src, int row_begin, int nrows, const DHasher::Axis& ax, std::int16_t* rows,
    int row_len, std::int16_t* columns, int cs) {
  constexpr int R = 8;  // 16 zmm accumulators + 2 coefficient vectors of the 32
  static_assert(R <= kRowBuffers, "row buffers");
  constexpr std::int32_t half = 1 << (kPrecisionBits - 1);
  for (int r = 0; r < nrows; r += R) {
    const int valid = std::min(R, nrows - r);
    for (int j = 0; j < valid; ++j) {
      widen_avx2(src.ptr<std::uint8_t>(row_begin + r + j), rows + j * row_len, ax.in_size);
    }
    for (int o = 0; o < ax.out_size; ++o) {
      const std::int16_t* h = ax.hi.data() + ax.offset[o];
      const std::int16_t* l = ax.lo.data() + ax.offset[o];
      const std::int16_t* p = rows + ax.first[o];
      __m512i ah[R], al[R];
  #pragma GCC unroll 8
    for (int j = 0; j < R; ++j) ah[j] = al[j] = _mm512_setzero_si512();
      for (int i = 0, n = ax.padded[o]; i < n; i += 32) {
        const __m512i ch = _mm512_loadu_si512(h + i);
        const __m512i cl = _mm512_loadu_si512(l + i);
#pragma GCC unroll 8
        for (int j = 0; j < R; ++j) {
          const __m512i v = _mm512_loadu_si512(p + j * row_len + i);
          ah[j] = _mm512_dpwssd_epi32(ah[j], v, ch);
          al[j] = _mm512_dpwssd_epi32(al[j], v, cl);
        }
      }
#pragma GCC unroll 8
      for (int j = 0; j < R && j < valid; ++j) {
        const __m512i s = _mm512_add_epi32(_mm512_slli_epi32(ah[j], 11), al[j]);
        columns[o * cs + r + j] = clip8(half + _mm512_reduce_add_epi32(s));
      }
    }
  }
}
#pragma GCC diagnostic pop
#endif  // ROBUS_DHASH_X86

const Pass kScalar{horizontal_scalar, dot_scalar, "scalar"};
#ifdef ROBUS_DHASH_X86
const Pass kSse2{horizontal_sse2, dot_sse2, "sse2"};
const Pass kAvx2{horizontal_avx2, dot_avx2, "avx2"};
const Pass kAvx512{horizontal_avx512, dot_avx512, "avx512"};

bool has_avx512() {
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512vnni");
}
#endif

const Pass* best_pass() {
#ifdef ROBUS_DHASH_X86
  __builtin_cpu_init();
  if (has_avx512()) return &kAvx512;
  if (__builtin_cpu_supports("avx2")) return &kAvx2;
  return &kSse2;
#else
  return &kScalar;
#endif
}

std::atomic<const Pass*> g_pass{nullptr};

const Pass& pass() {
  const Pass* p = g_pass.load(std::memory_order_acquire);
  if (!p) {
    p = best_pass();
    g_pass.store(p, std::memory_order_release);
  }
  return *p;
}

}  // namespace

namespace detail {
bool set_dhash_isa(const std::string& name) {
  if (name.empty()) {
    g_pass.store(best_pass());
    return true;
  }
  if (name == "scalar") {
    g_pass.store(&kScalar);
    return true;
  }
#ifdef ROBUS_DHASH_X86
  if (name == "sse2") {
    g_pass.store(&kSse2);
    return true;
  }
  if (name == "avx2" && __builtin_cpu_supports("avx2")) {
    g_pass.store(&kAvx2);
    return true;
  }
  if (name == "avx512" && has_avx512()) {
    g_pass.store(&kAvx512);
    return true;
  }
#endif
  return false;
}

const char* dhash_isa() { return pass().name; }
}  // namespace detail

// ---------------------------------------------------------------------------------------

DHasher::Axis DHasher::make_axis(int in_size, int out_size) {
  Axis ax;
  ax.in_size = in_size;
  ax.out_size = out_size;
  // Pillow: filterscale = scale = (double)(in1 - in0) / outSize, with float box edges.
  const float in0 = 0.0f;
  const float in1 = static_cast<float>(in_size);
  const double scale = static_cast<double>(in1 - in0) / out_size;
  const double filterscale = scale < 1.0 ? 1.0 : scale;
  const double support = 3.0 * filterscale;
  const double ss = 1.0 / filterscale;
  std::vector<double> w;
  std::vector<std::int32_t> k;
  for (int o = 0; o < out_size; ++o) {
    const double center = in0 + (o + 0.5) * scale;
    int xmin = static_cast<int>(center - support + 0.5);
    if (xmin < 0) xmin = 0;
    int xmax = static_cast<int>(center + support + 0.5);
    if (xmax > in_size) xmax = in_size;
    xmax -= xmin;
    if (xmax < 0) xmax = 0;
    w.assign(xmax, 0.0);
    double ww = 0.0;
    for (int x = 0; x < xmax; ++x) {
      w[x] = lanczos((x + xmin - center + 0.5) * ss);
      ww += w[x];
    }
    for (int x = 0; x < xmax; ++x) {
      if (ww != 0.0) w[x] /= ww;
    }
    k.assign(xmax, 0);
    for (int x = 0; x < xmax; ++x) {
      const double f = w[x] * (1 << kPrecisionBits);
      k[x] = w[x] < 0 ? static_cast<std::int32_t>(-0.5 + f) : static_cast<std::int32_t>(0.5 + f);
    }
    // Taps whose fixed-point coefficient is 0 (the kernel's tails) contribute nothing:
    // drop them at both ends so the vector loops do less work.
    int lead = 0;
    while (lead < xmax && k[lead] == 0) ++lead;
    int n = xmax;
    while (n > lead && k[n - 1] == 0) --n;
    const int first = lead < n ? xmin + lead : xmin;
    const int count = n - lead;
    const int offset = ax.k.size();
    const int padded = round_up(std::max(count, 1), kPad);
    ax.first.push_back(first);
    ax.count.push_back(count);
    ax.padded.push_back(padded);
    ax.offset.push_back(offset);
    ax.max_reach = std::max(ax.max_reach, first + padded);
    ax.k.resize(offset + padded, 0);
    ax.hi.resize(offset + padded, 0);
    ax.lo.resize(offset + padded, 0);
    for (int x = 0; x < count; ++x) {
      const std::int32_t c = k[lead + x];
      ax.k[offset + x] = c;
      ax.hi[offset + x] = static_cast<std::int16_t>(c >> 11);
      ax.lo[offset + x] = static_cast<std::int16_t>(c & 2047);
    }
  }
  return ax;
}

DHasher::DHasher() { (void)pass(); }

const DHasher::Axis& DHasher::axis_for(std::unordered_map<int, Axis>& cache, int in_size,
                                       int out_size) {
  auto it = cache.find(in_size);
  if (it == cache.end()) it = cache.emplace(in_size, make_axis(in_size, out_size)).first;
  return it->second;
}

void DHasher::resample(const cv::Mat& gray8, std::uint8_t out[72]) {
  if (gray8.empty() || gray8.type() != CV_8UC1 || gray8.dims != 2) {
    throw std::invalid_argument("DHasher: expected a non-empty CV_8UC1 image");
  }
  const int W = gray8.cols;
  const int H = gray8.rows;
  const Pass& ps = pass();
  const Axis& vert = axis_for(vertical_, H, kOutH);
  const bool need_h = W != kOutW;
  const bool need_v = H != kOutH;

  // Rows the vertical pass reads (Pillow's ybox_first / ybox_last, less the rows whose
  // coefficients are all zero).
  int row_begin = H;
  int row_end = 0;
  for (int y = 0; y < kOutH; ++y) {
    row_begin = std::min(row_begin, vert.first[y]);
    row_end = std::max(row_end, vert.first[y] + vert.count[y]);
  }
  if (row_end <= row_begin) row_end = row_begin = 0;
  const int nrows = row_end - row_begin;
  const int cs = round_up(std::max(nrows, vert.max_reach - row_begin), kPad);

  const std::size_t columns_size = static_cast<std::size_t>(cs) * kOutW;
  if (columns_.size() < columns_size) columns_.resize(columns_size);
  // Padding beyond nrows is read (times zero coefficients): keep it zero.
  for (int o = 0; o < kOutW; ++o) {
    std::fill(columns_.begin() + o * cs + nrows, columns_.begin() + (o + 1) * cs, std::int16_t{0});
  }

  if (need_h) {
    const Axis& hor = axis_for(horizontal_, W, kOutW);
    const int row_len = round_up(std::max(W, hor.max_reach), kPad);
    const std::size_t rows_size = static_cast<std::size_t>(kRowBuffers) * row_len;
    if (rows_.size() < rows_size) rows_.resize(rows_size);
    std::fill(rows_.begin(), rows_.begin() + rows_size, std::int16_t{0});
    ps.horizontal(gray8, row_begin, nrows, hor, rows_.data(), row_len, columns_.data(), cs);
  } else {
    for (int r = 0; r < nrows; ++r) {
      const std::uint8_t* s = gray8.ptr<std::uint8_t>(row_begin + r);
      for (int o = 0; o < kOutW; ++o) columns_[o * cs + r] = s[o];
    }
  }

  for (int y = 0; y < kOutH; ++y) {
    for (int x = 0; x < kOutW; ++x) {
      if (need_v) {
        const std::int16_t* p = columns_.data() + x * cs + (vert.first[y] - row_begin);
        out[y * kOutW + x] = clip8((1 << (kPrecisionBits - 1)) + ps.dot(p, vert, y));
      } else {
        out[y * kOutW + x] = static_cast<std::uint8_t>(columns_[x * cs + (y - row_begin)]);
      }
    }
  }
}

Hash64 DHasher::hash(const cv::Mat& gray8) {
  std::uint8_t px[kOutW * kOutH];
  resample(gray8, px);
  Hash64 h = 0;
  for (int y = 0; y < kOutH; ++y) {
    for (int x = 0; x < kOutW - 1; ++x) {
      h = (h << 1) | (px[y * kOutW + x + 1] > px[y * kOutW + x] ? 1u : 0u);
    }
  }
  return h;
}

Hash64 dhash(const cv::Mat& gray8) {
  thread_local DHasher hasher;
  return hasher.hash(gray8);
}

// ---------------------------------------------------------------------------------------

cv::Mat to_pillow_gray(const cv::Mat& decoded) {
  if (decoded.empty() || decoded.dims != 2) {
    throw std::invalid_argument("to_pillow_gray: empty or non-2D image");
  }
  const int depth = decoded.depth();
  const int cn = decoded.channels();
  if (depth == CV_8U && cn == 1) return decoded;
  if ((depth != CV_8U && depth != CV_16U) || cn < 1 || cn > 4) {
    throw std::invalid_argument("to_pillow_gray: unsupported image type " +
                                cv::typeToString(decoded.type()));
  }
  cv::Mat out(decoded.rows, decoded.cols, CV_8UC1);
  const int W = decoded.cols;
  auto l24 = [](unsigned r, unsigned g, unsigned b) {
    return static_cast<std::uint8_t>((r * 19595u + g * 38470u + b * 7471u + 0x8000u) >> 16);
  };
  for (int y = 0; y < decoded.rows; ++y) {
    std::uint8_t* d = out.ptr<std::uint8_t>(y);
    if (depth == CV_8U) {
      const std::uint8_t* s = decoded.ptr<std::uint8_t>(y);
      if (cn == 2) {
        for (int x = 0; x < W; ++x) d[x] = s[2 * x];
      } else {
        for (int x = 0; x < W; ++x) d[x] = l24(s[cn * x + 2], s[cn * x + 1], s[cn * x]);
      }
    } else {
      const std::uint16_t* s = decoded.ptr<std::uint16_t>(y);
      if (cn == 1) {
        for (int x = 0; x < W; ++x) d[x] = static_cast<std::uint8_t>(std::min<unsigned>(s[x], 255u));
      } else if (cn == 2) {
        for (int x = 0; x < W; ++x) d[x] = static_cast<std::uint8_t>(s[2 * x] >> 8);
      } else {
        for (int x = 0; x < W; ++x) {
          d[x] = l24(s[cn * x + 2] >> 8, s[cn * x + 1] >> 8, s[cn * x] >> 8);
        }
      }
    }
  }
  return out;
}

std::string to_hex(Hash64 hash) {
  static const char* digits = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; --i) {
    s[i] = digits[hash & 15u];
    hash >>= 4;
  }
  return s;
}

Hash64 from_hex(const std::string& text) {
  if (text.size() != 16) {
    throw std::invalid_argument("dhash: expected 16 hex digits, got '" + text + "'");
  }
  Hash64 h = 0;
  for (char c : text) {
    int v;
    if (c >= '0' && c <= '9') v = c - '0';
    else if (c >= 'a' && c <= 'f') v = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F') v = c - 'A' + 10;
    else throw std::invalid_argument("dhash: not a hex digit in '" + text + "'");
    h = (h << 4) | static_cast<Hash64>(v);
  }
  return h;
}

int hamming(Hash64 a, Hash64 b) { return __builtin_popcountll(a ^ b); }

// ---------------------------------------------------------------------------------------

cv::Mat load_gray(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(path, "cannot read: it is a directory, not an image");
  }
  errno = 0;
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    const int err = errno;
    throw InputError(path, std::string("cannot open file: ") + std::strerror(err ? err : ENOENT));
  }
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  if (size < 0) throw InputError(path, "cannot read file");
  if (size == 0) throw InputError(path, "empty file, not an image");
  f.seekg(0, std::ios::beg);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  if (!f.read(reinterpret_cast<char*>(bytes.data()), size)) {
    throw InputError(path, "cannot read file");
  }
  static const std::uint8_t png_magic[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  const char* kind = nullptr;
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), png_magic, 8) == 0) {
    kind = "PNG";
  } else if (bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF) {
    kind = "JPEG";
  } else if (bytes.size() >= 2 && bytes[0] == 'B' && bytes[1] == 'M') {
    kind = "BMP";
  } else {
    throw InputError(path, "not a PNG/JPEG/BMP image (unrecognised file signature)");
  }
  if (std::strcmp(kind, "JPEG") == 0) {
    // libjpeg only warns about a truncated JPEG and fills the rest with grey; Pillow
    // refuses it ("image file is truncated"). Require the end-of-image marker.
    std::size_t end = bytes.size();
    while (end > 2 && bytes[end - 1] == 0) --end;  // tolerate zero padding
    if (end < 4 || bytes[end - 2] != 0xFF || bytes[end - 1] != 0xD9) {
      throw InputError(path, "truncated JPEG image (no end-of-image marker)");
    }
  }
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw InputError(path, std::string("cannot decode ") + kind + " image: " + e.what());
  }
  if (decoded.empty() || decoded.rows <= 0 || decoded.cols <= 0) {
    throw InputError(path, std::string("cannot decode ") + kind +
                               " image (truncated, corrupt or zero size)");
  }
  try {
    return to_pillow_gray(decoded);
  } catch (const std::invalid_argument& e) {
    throw InputError(path, e.what());
  }
}

std::vector<Hash64> hash_files(const std::vector<std::string>& paths, int threads) {
  const std::size_t n = paths.size();
  std::vector<Hash64> out(n, 0);
  if (n == 0) return out;
  // One hasher (its scratch buffers) per worker; a failure names its file.
  std::vector<DHasher> hashers(static_cast<std::size_t>(resolve_threads(threads, n)));
  parallel_for(n, static_cast<int>(hashers.size()), [&](std::size_t i, int worker) {
    try {
      out[i] = hashers[static_cast<std::size_t>(worker)].hash(load_gray(paths[i]));
    } catch (const InputError&) {
      throw;
    } catch (const std::exception& e) {
      throw InputError(paths[i], e.what());
    }
  });
  return out;
}

}  // namespace robus::image
