#pragma once
// dHash ("difference hash") of an image, bit-compatible with the Python `imagehash`
// library's `dhash(image, hash_size=8)` on Pillow 9.4:
//
//   small = Image.open(p).convert('L').resize((9, 8), Image.LANCZOS)
//   bit   = small[row][col + 1] > small[row][col]     (strict; 8 rows x 8 comparisons)
//
// bits row-major, the first bit is the most significant, printed as 16 lowercase hex
// digits. Mostly black ultrasound frames make equal-pixel ties decide many bits, so the
// resize is an exact reproduction of Pillow's fixed-point (22 fractional bits) two-pass
// Lanczos resampling, not an approximation; see dhash.cpp for the details.
#include <cstddef>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <opencv2/core.hpp>

namespace robus::image {

using Hash64 = std::uint64_t;

// Converts a decoded image (as cv::imread(path, cv::IMREAD_UNCHANGED) gives it) to 8-bit
// grey exactly like Pillow's convert('L') of the same file:
//   CV_8UC1            unchanged (the result shares the input's pixels)
//   CV_8UC3 / CV_8UC4  BGR(A): L = (R*19595 + G*38470 + B*7471 + 0x8000) >> 16, alpha ignored
//                      (palette PNGs arrive here expanded, which is what Pillow's P -> L does)
//   CV_8UC2            grey + alpha: the grey channel
//   CV_16UC1           Pillow opens 16-bit grey as mode I and I -> L *clips* at 255
//                      (it does not scale): L = min(v, 255)
//   CV_16UC3 / 4       Pillow keeps the high byte of each sample, then the RGB formula
// Throws std::invalid_argument for any other type (float, signed, empty).
cv::Mat to_pillow_gray(const cv::Mat& decoded);

// Computes dHashes of 8-bit grey images. Resampling coefficients are cached per input
// width and height, and all scratch buffers are reused: after the first image of a given
// size no memory is allocated. Not thread safe: use one DHasher per thread.
class DHasher {
 public:
  DHasher();

  // gray8 must be CV_8UC1 (any stride, non-empty); throws std::invalid_argument otherwise.
  Hash64 hash(const cv::Mat& gray8);

  // The 9 x 8 image Pillow's resize((9, 8), LANCZOS) produces, row-major into out[72].
  void resample(const cv::Mat& gray8, std::uint8_t out[72]);

  // Fixed-point coefficients of one axis (in -> out samples), as Pillow computes them.
  struct Axis {
    int in_size = 0;
    int out_size = 0;
    // Pillow's taps of each output with the zero coefficients at both ends removed.
    std::vector<int> first;        // first input sample of each output
    std::vector<int> count;        // number of taps of each output
    std::vector<int> padded;       // count rounded up to a multiple of 32 (zero-filled)
    std::vector<int> offset;       // start of each output's taps in k/hi/lo
    std::vector<std::int32_t> k;   // the coefficients, 22 fractional bits
    std::vector<std::int16_t> hi;  // k >> 11 (arithmetic)
    std::vector<std::int16_t> lo;  // k & 2047, so k == hi * 2048 + lo exactly
    int max_reach = 0;             // max over outputs of first + padded
  };
  static Axis make_axis(int in_size, int out_size);

 private:
  const Axis& axis_for(std::unordered_map<int, Axis>& cache, int in_size, int out_size);

  std::unordered_map<int, Axis> horizontal_;  // keyed by input width
  std::unordered_map<int, Axis> vertical_;    // keyed by input height
  std::vector<std::int16_t> rows_;            // widened source rows (4), padded
  std::vector<std::int16_t> columns_;         // horizontal result, one int16 column per x
};

// Convenience: DHasher().hash(gray8) (uses a thread-local hasher).
Hash64 dhash(const cv::Mat& gray8);

// 16 lowercase hex digits, most significant first.
std::string to_hex(Hash64 hash);
// Parses exactly 16 hex digits (either case); throws std::invalid_argument otherwise.
Hash64 from_hex(const std::string& text);
// Number of differing bits (0..64).
int hamming(Hash64 a, Hash64 b);

// Reads a PNG, JPEG or BMP file and converts it with to_pillow_gray(). Throws
// robus::InputError(path, problem) for a missing or unreadable file, an empty file, a
// file that is not a PNG/JPEG/BMP image (checked by its magic bytes), or one that cannot
// be decoded (truncated, corrupt, zero size).
cv::Mat load_gray(const std::string& path);

// load_gray + DHasher::hash for every path, on `threads` threads (0 = hardware
// concurrency), one DHasher per thread. Results are in input order. If any file fails,
// the failure of the first such file (in input order) is rethrown as robus::InputError
// naming that file; files after a known failure are not started.
std::vector<Hash64> hash_files(const std::vector<std::string>& paths, int threads = 0);

namespace detail {
// Test/benchmark hook: forces one resampling kernel ("scalar", "sse2", "avx2"; "" = the
// best this CPU supports). All kernels give identical results. Returns false if the
// kernel is not available. Not meant to be called while hashing runs on other threads.
bool set_dhash_isa(const std::string& name);
// Name of the kernel in use.
const char* dhash_isa();
}  // namespace detail

}  // namespace robus::image
