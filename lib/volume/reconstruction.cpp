#include "volume/reconstruction.h"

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

// Gives every frame its own pixel mask, the footprint without its acoustic shadows (stored in
// `storage`); returns the number of pixels left out.
std::size_t mask_shadows(const ShadowDetector& detector, int width, int height, int threads,
                         std::vector<FrameToInsert>* frames, std::vector<std::uint8_t>* storage) {
  const std::size_t frame_px = static_cast<std::size_t>(width) * height, n = frames->size();
  storage->assign(frame_px * n, 0);
  std::vector<std::size_t> left_out(n, 0);
  parallel_for(n, std::max(1, threads), [&](std::size_t i) {
    left_out[i] = detector.mask_frame((*frames)[i].pixels, storage->data() + i * frame_px);
  });
  std::size_t total = 0;
  for (std::size_t i = 0; i < n; ++i) {
    (*frames)[i].pixel_mask = storage->data() + i * frame_px;
    total += left_out[i];
  }
  return total;
}

}  // namespace

ReconstructionResult reconstruct(const ReconstructionRequest& req,
                                 const std::function<void(std::size_t, std::size_t)>& progress) {
  ReconstructionResult res;
  TrackedFrames tracked = read_tracked_frames(req.input);
  if (tracked.size() == 0) throw InputError(req.input, "no frames");
  CompoundOptions& o = res.options;
  HoleFillingOptions hole;
  std::vector<PlusHoleKernel> plus_kernels;  // a PLUS configuration's hole filling, PLUS's rules
  bool fill = false;
  int skip = 1;
  std::string image_frame = "Image", reference_frame;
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
  res.image_frame = image_frame;
  res.reference_frame = reference_frame;
  const FrameSelection sel = select_frames(tracked, image_frame, reference_frame, skip);
  res.frames_total = tracked.size();
  res.frames_inserted = sel.frames.size();
  res.frames_skipped = sel.skipped_invalid;
  if (sel.frames.empty())
    throw InputError(req.input, "none of the " + std::to_string(tracked.size()) + " frames has a valid " + image_frame +
                                    "To" + reference_frame + " transform");
  std::vector<FrameToInsert> frames = sel.frames;
  if (!req.mask.empty()) {
    if (req.mask == "auto") {
      std::vector<const std::uint8_t*> px;
      for (const auto& f : frames) px.push_back(f.pixels);
      o.pixel_mask = footprint_mask(px, tracked.width, tracked.height);
      std::vector<FrameToInsert> kept;
      for (const auto& f : frames)
        if (!frame_is_empty(f.pixels, tracked.width, tracked.height, o.pixel_mask)) kept.push_back(f);
      res.frames_empty = frames.size() - kept.size();
      frames.swap(kept);
    } else {
      const cv::Mat m = cv::imread(req.mask, cv::IMREAD_GRAYSCALE);
      if (m.empty()) throw InputError(req.mask, "cannot read the mask image (PNG expected)");
      if (m.cols != tracked.width || m.rows != tracked.height)
        throw InputError(req.mask, "mask is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) + ", the frames are " +
                                       std::to_string(tracked.width) + "x" + std::to_string(tracked.height));
      o.pixel_mask.assign(m.datastart, m.dataend);
    }
    if (frames.empty()) throw InputError(req.input, "every frame is empty (no image content inside the mask)");
  }
  if (req.extent_mm) {
    const auto& e = *req.extent_mm;
    o.origin_mm = Eigen::Vector3d(std::min(e[0], e[3]), std::min(e[1], e[4]), std::min(e[2], e[5]));
    std::array<int, 3> size{};
    for (int k = 0; k < 3; ++k)
      size[static_cast<std::size_t>(k)] = static_cast<int>(std::abs(e[static_cast<std::size_t>(k + 3)] - e[static_cast<std::size_t>(k)]) / o.spacing_mm[k]) + 1;
    o.size = size;
  }
  res.frames_inserted = frames.size();
  // Acoustic shadows: each frame gets its own mask (the footprint without its shadows).
  std::vector<std::uint8_t> frame_masks;
  res.shadows_excluded = req.exclude_shadows.value_or(req.mask == "auto");
  if (res.shadows_excluded) {
    std::vector<std::uint8_t> footprint = o.pixel_mask;
    if (footprint.empty()) {
      std::vector<const std::uint8_t*> px;
      for (const auto& f : frames) px.push_back(f.pixels);
      footprint = footprint_mask(px, tracked.width, tracked.height);
    }
    // Pixel size (mm) from the image-to-reference scale, the same for every frame.
    const double pixel_mm = frames.front().image_to_reference.block<3, 1>(0, 0).norm();
    std::optional<ShadowDetector> detector;
    try {
      detector.emplace(footprint, tracked.width, tracked.height, pixel_mm, req.shadow);
    } catch (const RuntimeFailure& e) {
      if (req.exclude_shadows.has_value()) throw;  // asked for: say it cannot
      log::warn(req.input, ": ", e.what(), "; acoustic shadows are kept");
      res.shadows_excluded = false;
    }
    if (detector) {
      res.shadow_pixels = mask_shadows(*detector, tracked.width, tracked.height, req.threads, &frames, &frame_masks);
      std::size_t footprint_px = 0;
      for (auto v : footprint) footprint_px += v != 0;
      res.shadow_share = footprint_px ? double(res.shadow_pixels) / (double(footprint_px) * frames.size()) : 0.0;
    }
  }
  res.volume = output_geometry(frames, tracked.width, tracked.height, o);
  const std::size_t total = frames.size();
  insert_frames(&res.volume, frames, tracked.width, tracked.height, o,
                [&](std::size_t done) { if (progress) progress(done, total); });
  if (fill) {
    const auto h = plus_kernels.empty() ? fill_holes(&res.volume, hole) : fill_holes_plus(&res.volume, plus_kernels, req.threads);
    res.holes_filled = h.holes_filled;
    res.holes_were_filled = true;
  }
  res.voxels_filled = filled_voxels(res.volume);
  return res;
}

io::ImageFile volume_image(const Volume& v) {
  io::ImageFile im;
  im.size = v.size;
  im.spacing = v.spacing;
  im.origin = v.origin;
  im.voxels = v.voxels;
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


}  // namespace robus::volume
