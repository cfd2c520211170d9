#include "volume/reconstruction.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "core/log.h"
#include "core/parallel_for.h"
#include "core/provenance.h"
#include "volume/plus_config.h"

namespace robus::volume {

const char* interpolation_name(Interpolation i) { return i == Interpolation::kNearest ? "nearest" : "linear"; }
const char* compounding_name(Compounding c) {
  return c == Compounding::kMean ? "mean" : c == Compounding::kMaximum ? "max" : "latest";
}

nlohmann::json ReconstructionResult::to_json() const {
  return {{"image_frame", image_frame},
          {"reference_frame", reference_frame},
          {"frames_total", frames_total},
          {"frames_inserted", frames_inserted},
          {"frames_skipped", frames_skipped},
          {"frames_empty", frames_empty},
          {"size", {volume.size[0], volume.size[1], volume.size[2]}},
          {"origin_mm", {volume.origin[0], volume.origin[1], volume.origin[2]}},
          {"spacing_mm", {volume.spacing[0], volume.spacing[1], volume.spacing[2]}},
          {"interpolation", interpolation_name(options.interpolation)},
          {"compounding", compounding_name(options.compounding)},
          {"voxels_filled", voxels_filled},
          {"holes_filled", holes_filled},
          {"shadows", {{"excluded", shadows_excluded}, {"pixels", shadow_pixels}, {"share", shadow_share}}}};
}

namespace {

// Everything the configuration and the command line decide, before any frame is read.
struct Settings {
  CompoundOptions options;
  HoleFillingOptions hole;
  std::vector<PlusHoleKernel> plus_kernels;  // a PLUS configuration's hole filling, PLUS's rules
  bool fill = false;
  int skip = 1;
  std::string image_frame = "Image", reference_frame;
};

// The PLUS configuration (when given) and the request's overrides; adds the configuration's
// static transforms to `tracked`.
Settings configure(const ReconstructionRequest& req, TrackedFrames& tracked) {
  Settings st;
  CompoundOptions& o = st.options;
  HoleFillingOptions& hole = st.hole;
  std::vector<PlusHoleKernel>& plus_kernels = st.plus_kernels;
  bool& fill = st.fill;
  int& skip = st.skip;
  std::string& image_frame = st.image_frame;
  std::string& reference_frame = st.reference_frame;
  if (!req.plus_config.empty()) {
    const PlusConfig cfg = read_plus_config(req.plus_config);
    for (const auto& [name, m] : cfg.transforms) {
      // A per-frame transform of the same name in the file wins (PLUS does the same).
      if (!tracked.transforms.count(name)) tracked.static_transforms[name] = m;
    }
    if (!cfg.reconstruction)
      throw InputError(req.plus_config, "no <VolumeReconstruction> element");
    const auto& r = *cfg.reconstruction;
    image_frame = r.image_frame;
    reference_frame = r.reference_frame;
    const std::string at = "line " + std::to_string(r.line) + ": <VolumeReconstruction> ";
    // PLUS's arithmetic and its own extent corners, so that the configuration gives PLUS's volume.
    o.extent_rule = ExtentRule::kPlus;
    o.arithmetic = r.optimization == "NONE" ? PlusArithmetic::kNone
                   : r.optimization == "PARTIAL" ? PlusArithmetic::kPartial : PlusArithmetic::kFull;
    if (r.fan_angles_auto_detect)
      throw InputError(req.plus_config, at + "EnableFanAnglesAutoDetect=\"TRUE\": PLUS's per-frame fan detection is not "
                                              "reproduced by robus (give FanAnglesDeg, or use --mask auto)");
    if (r.fan_angles_deg && o.arithmetic != PlusArithmetic::kNone)
      throw InputError(req.plus_config, at + "FanAnglesDeg with Optimization=\"" + r.optimization +
                                              "\"" + (r.optimization_given ? "" : " (PLUS's default)") +
                                              ": PLUS's optimised fan clipping (per-row limits) is not reproduced by robus; set "
                                              "Optimization=\"NONE\"");
    if (r.number_of_threads.value_or(0) != 1)
      log::warn(req.plus_config, ": ", at, "NumberOfThreads=", r.number_of_threads ? std::to_string(*r.number_of_threads) : std::string("(absent: all cores)"),
                ": PLUS's threads split each frame's rows and paste them concurrently, so PLUS's own MEAN and LATEST volumes "
                "then depend on its thread count and timing; robus gives PLUS's one-thread volume at any --threads");
    if (r.output_spacing) o.spacing_mm = *r.output_spacing;
    if (r.output_origin && r.output_extent) {
      const auto& e = *r.output_extent;
      if (e[0] || e[2] || e[4])
        throw InputError(req.plus_config, at + "OutputExtent=\"" + std::to_string(e[0]) + " " + std::to_string(e[1]) + " " +
                                              std::to_string(e[2]) + " " + std::to_string(e[3]) + " " + std::to_string(e[4]) + " " +
                                              std::to_string(e[5]) + "\" does not start at 0: PLUS's paste paths do not all "
                                              "offset positions by the extent's lower bounds (its optimised trilinear path "
                                              "indexes from OutputOrigin), so robus does not reproduce it; give OutputOrigin at "
                                              "the first voxel and OutputExtent from 0");
      o.origin_mm = Eigen::Vector3d((*r.output_origin)[0] + e[0] * o.spacing_mm[0],
                                    (*r.output_origin)[1] + e[2] * o.spacing_mm[1],
                                    (*r.output_origin)[2] + e[4] * o.spacing_mm[2]);
      o.size = std::array<int, 3>{e[1] - e[0] + 1, e[3] - e[2] + 1, e[5] - e[4] + 1};
      for (int k : *o.size)
        if (k <= 0) throw InputError(req.plus_config, "OutputExtent is empty");
    }
    if (r.clip_origin && r.clip_size) o.clip = {(*r.clip_origin)[0], (*r.clip_origin)[1], (*r.clip_size)[0], (*r.clip_size)[1]};
    if (r.fan_angles_deg) {
      o.fan.angle_left_deg = (*r.fan_angles_deg)[0];
      o.fan.angle_right_deg = (*r.fan_angles_deg)[1];
      if (r.fan_origin_pixel) { o.fan.origin_x = (*r.fan_origin_pixel)[0]; o.fan.origin_y = (*r.fan_origin_pixel)[1]; }
      if (r.fan_radius_start_pixel) o.fan.radius_start = *r.fan_radius_start_pixel;
      if (r.fan_radius_stop_pixel) o.fan.radius_stop = *r.fan_radius_stop_pixel;
    }
    if (r.interpolation) o.interpolation = *r.interpolation == "LINEAR" ? Interpolation::kLinear : Interpolation::kNearest;
    if (r.compounding)
      o.compounding = *r.compounding == "MEAN" ? Compounding::kMean : *r.compounding == "MAXIMUM" ? Compounding::kMaximum : Compounding::kLatest;
    if (r.pixel_rejection_threshold) o.pixel_rejection_threshold = *r.pixel_rejection_threshold;
    if (r.fill_holes) fill = *r.fill_holes;
    skip = r.skip_interval;
    if (fill) {
      if (r.hole_filling.empty()) throw InputError(req.plus_config, "FillHoles=\"ON\" needs a <HoleFilling> element with kernels");
      for (const auto& k : r.hole_filling) {
        PlusHoleKernel p;
        p.type = k.type == "STICK" ? PlusHoleKernel::Type::kStick
                 : k.type == "GAUSSIAN" ? PlusHoleKernel::Type::kGaussian
                 : k.type == "GAUSSIAN_ACCUMULATION" ? PlusHoleKernel::Type::kGaussianAccumulation
                 : k.type == "NEAREST_NEIGHBOR" ? PlusHoleKernel::Type::kNearestNeighbor
                                                : PlusHoleKernel::Type::kDistanceWeightInverse;
        if (p.type != PlusHoleKernel::Type::kStick && (k.size < 1 || k.size % 2 == 0))
          throw InputError(req.plus_config, "line " + std::to_string(k.line) + ": <HoleFillingElement> Size=\"" +
                                                std::to_string(k.size) + "\" must be odd and positive");
        p.size = k.size;
        p.stdev = static_cast<float>(k.stdev);
        p.minimum_known_ratio = static_cast<float>(k.minimum_known_ratio);
        p.stick_length_limit = k.stick_length_limit;
        p.number_of_sticks_to_use = k.number_of_sticks_to_use;
        plus_kernels.push_back(p);
      }
    }
  }
  if (req.spacing_mm) {
    if (!(*req.spacing_mm > 0)) throw UsageError("--spacing must be positive");
    o.spacing_mm = Eigen::Vector3d::Constant(*req.spacing_mm);
    o.origin_mm.reset();
    o.size.reset();
  }
  if (req.interpolation) o.interpolation = *req.interpolation;
  if (req.compounding) o.compounding = *req.compounding;
  if (req.clip) o.clip = *req.clip;
  if (req.fill_holes) fill = *req.fill_holes;
  if (req.hole_kernel) {
    hole.kernel = *req.hole_kernel;
    plus_kernels.clear();  // robus's own kernel, as asked
  }
  if (req.image_frame) image_frame = *req.image_frame;
  if (req.reference_frame) reference_frame = *req.reference_frame;
  o.threads = req.threads;
  hole.threads = req.threads;
  if (o.clip.enabled() && (o.clip.x >= tracked.width || o.clip.y >= tracked.height || o.clip.x < 0 || o.clip.y < 0))
    throw UsageError("clip rectangle " + std::to_string(o.clip.x) + "," + std::to_string(o.clip.y) + "," +
                     std::to_string(o.clip.width) + "," + std::to_string(o.clip.height) + " lies outside the " +
                     std::to_string(tracked.width) + "x" + std::to_string(tracked.height) + " frames");
  if (reference_frame.empty()) {
    // No configuration: the frame the poses are expressed in (Reference, else the session's).
    const auto names = frame_names(tracked);
    for (const char* candidate : {"Reference", "Phantom", "Tracker"})
      if (std::find(names.begin(), names.end(), candidate) != names.end()) { reference_frame = candidate; break; }
    if (reference_frame.empty()) throw InputError(req.input, "cannot tell the reference frame; give --reference");
  }
  return st;
}

// Frames to insert (pixels not yet loaded): their indices into the tracked frames and their
// image -> reference matrices, the footprint mask on `options`, and the counts of the report.
struct InsertionList {
  std::vector<FrameToInsert> frames;  // pixels and masks set per batch
  std::vector<std::size_t> indices;
};

constexpr std::size_t kBatchFrames = 32;  // frames read (and shadow-masked) at a time

// Calls body(first, pixels) for consecutive batches of `indices` with their loaded pixels.
template <typename Body>
void for_each_batch(FrameImages& images, const std::vector<std::size_t>& indices, Body&& body) {
  for (std::size_t first = 0; first < indices.size(); first += kBatchFrames) {
    const std::vector<std::size_t> batch(indices.begin() + static_cast<std::ptrdiff_t>(first),
                                         indices.begin() + static_cast<std::ptrdiff_t>(std::min(indices.size(), first + kBatchFrames)));
    body(first, images.load(batch));
  }
}

std::vector<std::uint8_t> footprint_of(FrameImages& images, const std::vector<std::size_t>& indices, int width, int height) {
  std::vector<std::uint32_t> count;
  for_each_batch(images, indices, [&](std::size_t, const std::vector<const std::uint8_t*>& px) {
    for (const auto* p : px) count_nonzero_pixels(p, width, height, &count);
  });
  return footprint_from_counts(count, indices.size());
}

// --mask: the footprint ("auto", empty frames dropped) or a PNG's non-zero pixels, on `o`.
void apply_mask(const ReconstructionRequest& req, const TrackedFrames& tracked, FrameImages& images, CompoundOptions* o,
                InsertionList* list, ReconstructionResult* res) {
  if (req.mask.empty()) return;
  if (req.mask == "auto") {
    o->pixel_mask = footprint_of(images, list->indices, tracked.width, tracked.height);
    InsertionList kept;
    for_each_batch(images, list->indices, [&](std::size_t first, const std::vector<const std::uint8_t*>& px) {
      for (std::size_t k = 0; k < px.size(); ++k)
        if (!frame_is_empty(px[k], tracked.width, tracked.height, o->pixel_mask)) {
          kept.frames.push_back(list->frames[first + k]);
          kept.indices.push_back(list->indices[first + k]);
        }
    });
    res->frames_empty = list->frames.size() - kept.frames.size();
    *list = std::move(kept);
  } else {
    const cv::Mat m = cv::imread(req.mask, cv::IMREAD_GRAYSCALE);
    if (m.empty()) throw InputError(req.mask, "cannot read the mask image (PNG expected)");
    if (m.cols != tracked.width || m.rows != tracked.height)
      throw InputError(req.mask, "mask is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) + ", the frames are " +
                                     std::to_string(tracked.width) + "x" + std::to_string(tracked.height));
    o->pixel_mask.assign(m.datastart, m.dataend);
  }
  if (list->frames.empty()) throw InputError(req.input, "every frame is empty (no image content inside the mask)");
}

// The acoustic-shadow detector of the footprint (nullopt when shadows are kept or cannot be
// found, with a warning unless they were asked for).
// `footprint_pixels`: the footprint's size, for the shadows' share.
std::optional<ShadowDetector> shadow_detector(const ReconstructionRequest& req, const TrackedFrames& tracked,
                                              FrameImages& images, const CompoundOptions& o, const InsertionList& list,
                                              ReconstructionResult* res, std::size_t* footprint_pixels) {
  res->shadows_excluded = req.exclude_shadows.value_or(req.mask == "auto");
  if (!res->shadows_excluded) return std::nullopt;
  const std::vector<std::uint8_t> footprint =
      o.pixel_mask.empty() ? footprint_of(images, list.indices, tracked.width, tracked.height) : o.pixel_mask;
  *footprint_pixels = static_cast<std::size_t>(std::count_if(footprint.begin(), footprint.end(), [](std::uint8_t v) { return v != 0; }));
  // Pixel size (mm) from the image-to-reference scale, the same for every frame.
  const double pixel_mm = list.frames.front().image_to_reference.block<3, 1>(0, 0).norm();
  std::optional<ShadowDetector> detector;
  try {
    detector.emplace(footprint, tracked.width, tracked.height, pixel_mm, req.shadow);
  } catch (const RuntimeFailure& e) {
    if (req.exclude_shadows.has_value()) throw;  // asked for: say it cannot
    log::warn(req.input, ": ", e.what(), "; acoustic shadows are kept");
    res->shadows_excluded = false;
  }
  return detector;
}

// Planes beyond a block that hole filling reads (the kernels' reach along z).
int hole_filling_reach(const Settings& st) {
  if (!st.fill) return 0;
  if (st.plus_kernels.empty())
    return st.hole.kernel == HoleKernel::kStick ? std::max(0, st.hole.stick_length_limit - 1) : std::max(0, st.hole.size / 2);
  int reach = 0;
  for (const auto& k : st.plus_kernels)
    reach = std::max(reach, k.type == PlusHoleKernel::Type::kStick ? k.stick_length_limit - 1 : (k.size - 1) / 2);
  return std::max(0, reach);
}

// Inner planes per block: the whole volume when small, else blocks whose buffers (with the
// halo) hold about a tenth of the volume's voxels, at least twice the halo thick.
int block_planes(const ReconstructionRequest& req, const Volume& grid, int halo) {
  const int nz = grid.size[2];
  if (req.block_planes > 0) return std::min(nz, req.block_planes);
  if (grid.count() <= (std::size_t{1} << 24)) return nz;
  const int planes = static_cast<int>(std::ceil(nz / 10.0)) - 2 * halo;
  return std::min(nz, std::max({planes, 2 * halo, 1}));
}

// Each frame's footprint without its shadows into `masks` (frame k at k * frame_px); returns
// the pixels left out of each.
std::vector<std::size_t> mask_shadows(const ShadowDetector& detector, const std::vector<const std::uint8_t*>& px,
                                      std::size_t frame_px, int threads, std::vector<std::uint8_t>* masks) {
  std::vector<std::size_t> left_out(px.size(), 0);
  parallel_for(px.size(), std::max(1, threads), [&](std::size_t k) {
    left_out[k] = detector.mask_frame(px[k], masks->data() + k * frame_px);
  });
  return left_out;
}

std::size_t zero_count(const std::uint16_t* a, std::size_t n) {
  std::size_t z = 0;
  for (std::size_t i = 0; i < n; ++i) z += a[i] == 0;
  return z;
}

// Compounds `list` into `out` (geometry set) block of planes by block: each block, widened by
// the hole filling's reach, is inserted from the frames that reach it (read a batch at a time,
// shadow-masked as they come), hole-filled, and its own planes copied out. Every voxel is the
// one a whole-volume pass gives (positions in the whole grid; the halo holds every voxel the
// filling reads). Memory: the output's voxels (and accumulation when asked) plus one block.
void compound_by_blocks(const ReconstructionRequest& req, const Settings& st, const TrackedFrames& tracked,
                        FrameImages& images, const ShadowDetector* detector, const InsertionList& list, Volume* out,
                        ReconstructionResult* res, const std::function<void(std::size_t, std::size_t)>& progress) {
  const CompoundOptions& o = st.options;
  const int nz = out->size[2];
  const std::size_t plane = static_cast<std::size_t>(out->size[0]) * out->size[1];
  out->voxels.assign(out->count(), 0);
  if (req.keep_accumulation) out->accumulation.assign(out->count(), 0);
  const int halo = hole_filling_reach(st);
  const int inner = block_planes(req, *out, halo);
  std::vector<std::pair<int, int>> reach(list.frames.size());
  for (std::size_t i = 0; i < reach.size(); ++i) reach[i] = frame_planes(*out, list.frames[i], tracked.width, tracked.height, o);
  struct Block { int z0, z1, p0, p1; std::vector<std::size_t> frames; };  // own planes, with halo, frames (into list)
  std::vector<Block> blocks;
  std::size_t total = 0;
  for (int z0 = 0; z0 < nz; z0 += inner) {
    Block b{z0, std::min(nz, z0 + inner), std::max(0, z0 - halo), std::min(nz, z0 + inner + halo), {}};
    for (std::size_t i = 0; i < reach.size(); ++i)
      if (reach[i].second >= b.p0 && reach[i].first < b.p1) b.frames.push_back(i);
    total += b.frames.size();
    blocks.push_back(std::move(b));
  }
  const std::size_t frame_px = static_cast<std::size_t>(tracked.width) * tracked.height;
  std::vector<std::uint8_t> masks(detector ? frame_px * kBatchFrames : 0);
  std::vector<std::uint8_t> shadow_counted(detector ? list.frames.size() : 0, 0);
  std::size_t done = 0;
  for (const Block& b : blocks) {
    Volume part;
    insert_frames_into_planes(*out, {b.p0, b.p1}, &part, {}, tracked.width, tracked.height, o);  // allocates
    std::vector<std::size_t> indices;
    for (std::size_t i : b.frames) indices.push_back(list.indices[i]);
    for_each_batch(images, indices, [&](std::size_t first, const std::vector<const std::uint8_t*>& px) {
      std::vector<FrameToInsert> batch(px.size());
      for (std::size_t k = 0; k < px.size(); ++k) {
        batch[k] = list.frames[b.frames[first + k]];
        batch[k].pixels = px[k];
      }
      if (detector) {
        const std::vector<std::size_t> left_out = mask_shadows(*detector, px, frame_px, req.threads, &masks);
        for (std::size_t k = 0; k < px.size(); ++k) {
          batch[k].pixel_mask = masks.data() + k * frame_px;
          const std::size_t frame = b.frames[first + k];
          if (!shadow_counted[frame]) res->shadow_pixels += left_out[k];
          shadow_counted[frame] = 1;
        }
      }
      insert_frames_into_planes(*out, {b.p0, b.p1}, &part, batch, tracked.width, tracked.height, o,
                                [&](std::size_t n) { if (progress) progress(done + n, total); });
      done += batch.size();
    });
    const std::size_t own_first = static_cast<std::size_t>(b.z0 - b.p0) * plane, own = static_cast<std::size_t>(b.z1 - b.z0) * plane;
    if (st.fill) {
      const std::size_t holes_before = zero_count(part.accumulation.data() + own_first, own);
      HoleFillingOptions hole = st.hole;
      hole.threads = req.threads;
      if (st.plus_kernels.empty()) fill_holes(&part, hole);
      else fill_holes_plus(&part, st.plus_kernels, req.threads);
      res->holes_filled += holes_before - zero_count(part.accumulation.data() + own_first, own);
    }
    res->voxels_filled += own - zero_count(part.accumulation.data() + own_first, own);
    const std::size_t dst = static_cast<std::size_t>(b.z0) * plane;
    std::copy_n(part.voxels.begin() + static_cast<std::ptrdiff_t>(own_first), own, out->voxels.begin() + static_cast<std::ptrdiff_t>(dst));
    if (req.keep_accumulation)
      std::copy_n(part.accumulation.begin() + static_cast<std::ptrdiff_t>(own_first), own,
                  out->accumulation.begin() + static_cast<std::ptrdiff_t>(dst));
  }
  res->holes_were_filled = st.fill;
  if (detector) {
    // The report's shadow figures cover every inserted frame, also those outside the volume.
    std::vector<std::size_t> rest;
    for (std::size_t i = 0; i < shadow_counted.size(); ++i)
      if (!shadow_counted[i]) rest.push_back(list.indices[i]);
    for_each_batch(images, rest, [&](std::size_t, const std::vector<const std::uint8_t*>& px) {
      for (auto n : mask_shadows(*detector, px, frame_px, req.threads, &masks)) res->shadow_pixels += n;
    });
  }
}

}  // namespace

ReconstructionResult reconstruct(const ReconstructionRequest& req,
                                 const std::function<void(std::size_t, std::size_t)>& progress) {
  ReconstructionResult res;
  // A session's images stay in the file and are read a batch at a time.
  TrackedFrames tracked = read_tracked_poses(req.input);
  if (tracked.size() == 0) throw InputError(req.input, "no frames");
  Settings st = configure(req, tracked);
  CompoundOptions& o = st.options;
  res.image_frame = st.image_frame;
  res.reference_frame = st.reference_frame;
  const FrameSelection sel = select_frames(tracked, st.image_frame, st.reference_frame, st.skip);
  res.frames_total = tracked.size();
  res.frames_skipped = sel.skipped_invalid;
  if (sel.frames.empty())
    throw InputError(req.input, "none of the " + std::to_string(tracked.size()) + " frames has a valid " + st.image_frame +
                                    "To" + st.reference_frame + " transform");
  InsertionList list{sel.frames, sel.indices};
  FrameImages images(tracked);
  apply_mask(req, tracked, images, &o, &list, &res);
  if (req.extent_mm) {
    const auto& e = *req.extent_mm;
    o.origin_mm = Eigen::Vector3d(std::min(e[0], e[3]), std::min(e[1], e[4]), std::min(e[2], e[5]));
    std::array<int, 3> size{};
    for (int k = 0; k < 3; ++k)
      size[static_cast<std::size_t>(k)] = static_cast<int>(std::abs(e[static_cast<std::size_t>(k + 3)] - e[static_cast<std::size_t>(k)]) / o.spacing_mm[k]) + 1;
    o.size = size;
  }
  res.frames_inserted = list.frames.size();
  std::size_t footprint_px = 0;
  const std::optional<ShadowDetector> detector = shadow_detector(req, tracked, images, o, list, &res, &footprint_px);
  res.options = o;
  res.volume = output_geometry(list.frames, tracked.width, tracked.height, o);
  compound_by_blocks(req, st, tracked, images, detector ? &*detector : nullptr, list, &res.volume, &res, progress);
  if (detector)
    res.shadow_share = footprint_px ? double(res.shadow_pixels) / (double(footprint_px) * list.frames.size()) : 0.0;
  return res;
}

namespace {

// The header of a volume image: geometry and provenance, no voxels.
io::ImageFile volume_header(const Volume& v) {
  io::ImageFile im;
  im.size = v.size;
  im.spacing = v.spacing;
  im.origin = v.origin;
  im.fields.emplace_back("AnatomicalOrientation", "RAI");
  const auto& p = provenance();
  im.fields.emplace_back("RobusTool", p.tool + " " + p.version);
  std::string cl = p.command_line;
  for (auto& c : cl) if (c == '\n' || c == '\r') c = ' ';
  im.fields.emplace_back("RobusCommandLine", cl);
  im.fields.emplace_back("RobusCreated", p.created_utc);
  im.fields.emplace_back("RobusUnits", "mm");
  return im;
}

}  // namespace

io::ImageFile volume_image(const Volume& v) {
  io::ImageFile im = volume_header(v);
  im.voxels = v.voxels;
  return im;
}

io::ImageFile volume_image(Volume&& v) {
  io::ImageFile im = volume_header(v);
  im.voxels = std::move(v.voxels);
  v.voxels.clear();
  return im;
}

}  // namespace robus::volume
