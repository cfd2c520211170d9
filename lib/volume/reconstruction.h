#pragma once
// compound's whole job: tracked frames + (optional) PLUS configuration + command-line
// overrides -> volume, so that a PLUS user's configuration runs unchanged and every setting
// can still be changed from the command line.
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "io/image_file.h"
#include "volume/compounding.h"
#include "volume/hole_filling.h"
#include "volume/shadow_mask.h"

namespace robus::volume {

struct ReconstructionRequest {
  std::string input;        // .h5 session (synchronised) or PLUS sequence .mha/.nrrd
  std::string plus_config;  // optional PLUS XML
  // Overrides (take precedence over the configuration).
  std::optional<double> spacing_mm;
  std::optional<Interpolation> interpolation;
  std::optional<Compounding> compounding;
  std::optional<bool> fill_holes;
  std::optional<HoleKernel> hole_kernel;
  std::optional<ClipRectangle> clip;
  std::optional<std::string> image_frame, reference_frame;
  // Output box (mm: x0, y0, z0, x1, y1, z1) instead of the frames' bounding box.
  std::optional<std::array<double, 6>> extent_mm;
  // "auto": insert only the probe's footprint (pixels non-zero in >= 5 % of frames) and skip
  // empty frames (no contact); else a PNG whose non-zero pixels are inserted; "" = all pixels.
  std::string mask;
  // Leave acoustic shadows out (volume/shadow_mask.h). Unset: on with mask "auto", else off
  // (a PLUS configuration then gives PLUS's volume).
  std::optional<bool> exclude_shadows;
  ShadowOptions shadow;
  int threads = 1;
  // Memory: the volume is compounded a block of z planes at a time (widened by the hole
  // filling's reach), so that only the output's 8-bit voxels and one block's buffers are held.
  // Planes per block; 0 = automatic (the whole volume up to 16 M voxels, else a tenth of it).
  int block_planes = 0;
  // Keep the whole accumulation buffer in the result (2 more bytes per voxel); else the result
  // has the voxels only.
  bool keep_accumulation = false;
};

struct ReconstructionResult {
  Volume volume;  // accumulation only with ReconstructionRequest::keep_accumulation
  CompoundOptions options;
  std::string image_frame, reference_frame;
  std::size_t frames_total = 0, frames_inserted = 0, frames_skipped = 0, frames_empty = 0;
  std::size_t voxels_filled = 0, holes_filled = 0;
  bool holes_were_filled = false;
  bool shadows_excluded = false;
  std::size_t shadow_pixels = 0;   // pixels left out as acoustic shadow (inserted frames)
  double shadow_share = 0;         // of the inserted frames' footprint pixels
  nlohmann::json to_json() const;
};

ReconstructionResult reconstruct(const ReconstructionRequest& request,
                                 const std::function<void(std::size_t done, std::size_t total)>& progress = {});

// The volume as a MetaImage/NRRD image (mm, LPS numbers as PLUS writes them, identity axes);
// the second form takes the voxels over instead of copying them.
io::ImageFile volume_image(const Volume& v);
io::ImageFile volume_image(Volume&& v);

const char* interpolation_name(Interpolation i);
const char* compounding_name(Compounding c);

}  // namespace robus::volume
