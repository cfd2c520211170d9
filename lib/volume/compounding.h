#pragma once
// Pixel-based volume reconstruction (compounding) of tracked 2-D frames, following the
// documented algorithm of PLUS's vtkPasteSliceIntoVolume (unoptimised path) so that a PLUS
// configuration reproduces PLUS's volume voxel for voxel:
//  - every pixel of the clip rectangle / fan mask is mapped by
//    VolumeIndexFromImagePixel = (T(origin) S(spacing))^-1 * ImageToReference
//    computed as (m0*x + m1*y) + m3 per coordinate, in double;
//  - nearest: the voxel at round(p) (round = floor(x + 0.5) on a 2^-16 grid, as PLUS's fast
//    rounding); linear: reverse trilinear splat onto the 8 voxels around p;
//  - MEAN keeps a fixed-point accumulation buffer (256 = one whole pixel, saturating at 65535),
//    nearest with integer arithmetic, linear with the weighted running mean rounded to a grey
//    level at every insertion; MAXIMUM and LATEST as PLUS (linear: only weights >= 1/8).
//  - the output extent is the bounding box of the clipped frame corners, int((max-min)/spacing)
//    + 1 voxels (as PLUS's reference volumes; ExtentRule::kCeil keeps the far corners), origin at
//    the minimum corner. ExtentRule::kPlus is PLUS's own corner set: the far row of a clip
//    rectangle is y + height even where that is one row below the image (PLUS's spine
//    reference, 105 slices; clamping it gives 104).
//  - PlusArithmetic follows PLUS's Optimization setting: NONE (unoptimised path, the default),
//    PARTIAL (the same doubles summed per row, (m3 + y m1) + x m0) or FULL (nearest only: the
//    index matrix in 14-bit fixed point, positions summed in integers, round = floor(p + 1/2)).
// Threads split the volume into slabs along z and each thread inserts every frame in order
// into its own slab only, so any number of threads gives exactly the single-thread volume.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "volume/tracked_frames.h"

namespace robus::volume {

enum class Interpolation { kNearest, kLinear };
enum class Compounding { kMean, kMaximum, kLatest };
enum class ExtentRule { kTruncate, kCeil, kPlus };
enum class PlusArithmetic { kNone, kPartial, kFull };

struct ClipRectangle {
  int x = 0, y = 0, width = 0, height = 0;  // pixels; disabled when width or height is 0
  bool enabled() const { return width > 0 && height > 0; }
};

// Fan mask of curvilinear probes (PLUS FanAnglesDeg, FanOriginPixel, FanRadius*Pixel).
struct FanMask {
  double angle_left_deg = 0.0, angle_right_deg = 0.0;
  double origin_x = 0.0, origin_y = 0.0;          // pixels
  double radius_start = 0.0, radius_stop = 500.0;  // pixels
  bool enabled() const { return angle_left_deg != 0.0 || angle_right_deg != 0.0; }
};

struct CompoundOptions {
  Eigen::Vector3d spacing_mm{0.5, 0.5, 0.5};
  Interpolation interpolation = Interpolation::kNearest;
  Compounding compounding = Compounding::kMean;
  ClipRectangle clip;
  FanMask fan;
  // Fixed output geometry (PLUS OutputOrigin + OutputExtent); automatic when absent.
  std::optional<Eigen::Vector3d> origin_mm;
  std::optional<std::array<int, 3>> size;
  ExtentRule extent_rule = ExtentRule::kTruncate;
  PlusArithmetic arithmetic = PlusArithmetic::kNone;
  // Pixels darker than this are not inserted (PLUS PixelRejectionThreshold); off by default.
  double pixel_rejection_threshold = -std::numeric_limits<double>::infinity();
  // Per-pixel mask (height x width, non-zero = insert), e.g. the probe's footprint; empty = all.
  std::vector<std::uint8_t> pixel_mask;
  int threads = 1;
};

// The footprint of the probe: pixels that are non-zero in at least `min_share` of the frames
// (the fan of a curvilinear probe, without its black surround).
std::vector<std::uint8_t> footprint_mask(const std::vector<const std::uint8_t*>& frames, int width, int height,
                                         double min_share = 0.05);

// The same in two steps, for frames read a batch at a time: add each frame's non-zero pixels to
// `count` (one counter per pixel, sized on first use), then the mask of pixels non-zero in at
// least `min_share` of `frames` frames.
void count_nonzero_pixels(const std::uint8_t* frame, int width, int height, std::vector<std::uint32_t>* count);
std::vector<std::uint8_t> footprint_from_counts(const std::vector<std::uint32_t>& count, std::size_t frames,
                                                double min_share = 0.05);

// A frame is empty (probe not in contact: no image) when fewer than `min_share` of its masked
// pixels are non-zero.
bool frame_is_empty(const std::uint8_t* frame, int width, int height, const std::vector<std::uint8_t>& mask,
                    double min_share = 0.01);

struct Volume {
  std::array<int, 3> size{0, 0, 0};
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();   // mm, centre of voxel (0,0,0)
  Eigen::Vector3d spacing{1.0, 1.0, 1.0};             // mm
  std::vector<std::uint8_t> voxels;                    // x fastest
  std::vector<std::uint16_t> accumulation;             // 256 = one whole pixel; 0 = empty
  std::size_t count() const { return static_cast<std::size_t>(size[0]) * size[1] * size[2]; }
};

// One frame to insert: pixels (height x width) and its pixel -> reference (mm) matrix.
struct FrameToInsert {
  const std::uint8_t* pixels = nullptr;
  Eigen::Matrix4d image_to_reference = Eigen::Matrix4d::Identity();
  // This frame's own pixel mask (height x width, non-zero = insert), used instead of
  // CompoundOptions::pixel_mask, e.g. the footprint without the frame's acoustic shadows.
  const std::uint8_t* pixel_mask = nullptr;
};

// PLUS's automatic output geometry for these frames (throws InputError-free RuntimeFailure
// when there are no frames).
Volume output_geometry(const std::vector<FrameToInsert>& frames, int width, int height, const CompoundOptions& options);

// Insert frames (in order) into `volume`, which must have its geometry set; allocates the
// voxel and accumulation buffers when empty. `progress(frames_done)` from one thread.
void insert_frames(Volume* volume, const std::vector<FrameToInsert>& frames, int width, int height,
                   const CompoundOptions& options, const std::function<void(std::size_t)>& progress = {});

// A block of consecutive z planes [z_begin, z_end) of a volume's voxel grid.
struct PlaneRange {
  int z_begin = 0, z_end = 0;
};

// Insert frames (in order) into the planes `planes` of `grid`'s voxel grid only, so that a large
// volume can be compounded block by block in bounded memory. `grid` gives the geometry (its
// buffers are not used); `part` holds exactly those planes: size = grid's x and y and the
// block's plane count, origin at its first plane; allocated (zeros) when its buffers are empty.
// Positions are computed in the whole grid's index space, so every voxel of the block gets
// exactly the value and accumulation insert_frames gives it in the whole volume. Frames that
// cannot reach the block are skipped. `progress(frames_done)` from one thread.
void insert_frames_into_planes(const Volume& grid, PlaneRange planes, Volume* part, const std::vector<FrameToInsert>& frames,
                               int width, int height, const CompoundOptions& options,
                               const std::function<void(std::size_t)>& progress = {});

// Planes [first, last] of `grid` (inclusive, conservative by two planes) that a frame's inserted
// pixels can reach; the whole int range when the frame lies too far away to tell.
std::pair<int, int> frame_planes(const Volume& grid, const FrameToInsert& frame, int width, int height,
                                 const CompoundOptions& options);

// The image -> reference chain of each usable frame of `tracked` (invalid transforms and
// images are skipped and counted). Throws InputError when the frames do not connect the two
// coordinate frames at all.
struct FrameSelection {
  std::vector<FrameToInsert> frames;
  std::vector<std::size_t> indices;  // into tracked
  std::size_t skipped_invalid = 0;
};
FrameSelection select_frames(const TrackedFrames& tracked, const std::string& image_frame,
                             const std::string& reference_frame, int skip_interval = 1);

std::size_t filled_voxels(const Volume& v);

// Which voxels hold ultrasound (1) and which none reached (0), from the accumulation buffer:
// a voxel imaged at grey 0 (a cyst's fluid in MEAN) and a voxel never imaged look alike in
// the 8-bit volume. Same grid as `v` (x fastest); empty when `v` has no accumulation.
std::vector<std::uint8_t> coverage_mask(const Volume& v);

// Vector instructions (AVX2, chosen at run time when the CPU has them) give bit-identical
// volumes; tests switch them off to check that against the portable code.
void set_vector_instructions(bool enabled);

}  // namespace robus::volume
