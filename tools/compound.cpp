// compound: a 3-D volume from tracked ultrasound frames (pixel-based reconstruction as PLUS's
// volume reconstructor; a PLUS configuration runs unchanged).
#include <cmath>
#include <sstream>

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/provenance.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/progress.h"
#include "io/image_file.h"
#include "io/json_schema.h"
#include "volume/reconstruction.h"

int main(int argc, char** argv) {
  robus::Command cmd("compound", "Compound tracked ultrasound frames into a 3-D volume (MetaImage or NRRD, mm).");
  robus::volume::ReconstructionRequest req;
  std::string interpolation, compounding, clip, kernel, report, reference, image;
  double spacing = 0;
  bool fill = false;
  cmd.cli().add_option("TRACKED", req.input, "Tracked frames: sync-frames output (.h5) or a PLUS sequence (.mha, .nrrd)")->required();
  cmd.add_output("Volume: .mha or .nrrd");
  cmd.cli().add_option("--plus-config", req.plus_config, "PLUS configuration XML (CoordinateDefinitions, VolumeReconstruction)");
  cmd.cli().add_option("--spacing", spacing, "Isotropic voxel spacing (mm); default the configuration's, else 0.5");
  cmd.cli().add_option("--interpolation", interpolation, "nearest or linear (default the configuration's, else nearest)")
      ->check(CLI::IsMember({"nearest", "linear"}));
  cmd.cli().add_option("--compounding", compounding, "mean, max or latest (default the configuration's, else mean)")
      ->check(CLI::IsMember({"mean", "max", "latest"}));
  cmd.cli().add_flag("--fill-holes", fill, "Fill voxels no pixel reached (kernel: --hole-kernel)");
  cmd.cli().add_option("--hole-kernel", kernel, "stick or gaussian (default the configuration's, else stick)")
      ->check(CLI::IsMember({"stick", "gaussian"}));
  cmd.cli().add_option("--clip", clip, "Clip rectangle X,Y,W,H in pixels");
  cmd.cli().add_option("--reference", reference, "Reference coordinate frame (default the configuration's, else Reference/Phantom/Tracker)");
  cmd.cli().add_option("--image-frame", image, "Image coordinate frame (default Image)");
  cmd.cli().add_option("--threads", req.threads, "Threads (any number gives the same volume)")
      ->capture_default_str()->check(CLI::Range(1, 256));
  std::string extent;
  cmd.cli().add_option("--extent", extent, "Output box X0,Y0,Z0,X1,Y1,Z1 in the reference frame (mm); default the frames' bounding box");
  cmd.cli().add_option("--mask", req.mask, "auto (the probe's footprint; empty frames skipped) or a PNG of the pixels to insert");
  std::string shadows = "auto";
  cmd.cli().add_option("--shadows", shadows,
                       "exclude: leave acoustic shadows (black to the end of the beam, and their penumbra) out of every frame; "
                       "keep: insert them; auto: exclude with --mask auto, else keep")
      ->capture_default_str()->check(CLI::IsMember({"auto", "exclude", "keep"}));
  cmd.cli().add_option("--shadow-threshold", req.shadow.dark_fraction,
                       "A beam is in shadow where its mean over the next 3 mm stays below this share of the frame's tissue level to the end")
      ->capture_default_str()->check(CLI::Range(0.01, 0.99));
  cmd.cli().add_option("--shadow-margin", req.shadow.margin_mm, "Widening of each shadow across the beams (mm; the penumbra)")
      ->capture_default_str()->check(CLI::Range(0.0, 20.0));
  cmd.cli().add_option("--report", report, "Write a JSON report (- for stdout)");
  std::string coverage;
  cmd.cli().add_option("--coverage", coverage,
                       "Write the coverage mask (.mha or .nrrd, same grid: 1 = the voxel holds ultrasound, even at grey 0; "
                       "0 = no pixel reached it); for segment-lesion --coverage (2 more bytes per voxel while compounding)");

  return cmd.main(argc, argv, [&] {
    robus::io::image_output_format(cmd.output());  // refuse a wrong extension before the work
    robus::check_output_writable(cmd.output(), cmd.force());
    if (!report.empty()) robus::check_output_writable(report, cmd.force());
    if (!coverage.empty()) {
      robus::io::image_output_format(coverage);
      robus::check_output_writable(coverage, cmd.force());
      req.keep_accumulation = true;
    }
    if (spacing != 0) req.spacing_mm = spacing;
    if (!interpolation.empty())
      req.interpolation = interpolation == "linear" ? robus::volume::Interpolation::kLinear : robus::volume::Interpolation::kNearest;
    if (!compounding.empty())
      req.compounding = compounding == "mean" ? robus::volume::Compounding::kMean
                        : compounding == "max" ? robus::volume::Compounding::kMaximum
                                               : robus::volume::Compounding::kLatest;
    if (fill) req.fill_holes = true;
    if (shadows != "auto") req.exclude_shadows = shadows == "exclude";
    if (!kernel.empty()) {
      robus::volume::HoleKernel k;
      robus::volume::parse_hole_kernel(kernel, &k);
      req.hole_kernel = k;
    }
    if (!reference.empty()) req.reference_frame = reference;
    if (!image.empty()) req.image_frame = image;
    if (!clip.empty()) {
      std::istringstream is(clip);
      int v[4];
      char c1, c2, c3;
      if (!(is >> v[0] >> c1 >> v[1] >> c2 >> v[2] >> c3 >> v[3]) || c1 != ',' || c2 != ',' || c3 != ',' || v[2] <= 0 || v[3] <= 0)
        throw robus::UsageError("--clip: expected X,Y,W,H with positive W and H, got '" + clip + "'");
      req.clip = robus::volume::ClipRectangle{v[0], v[1], v[2], v[3]};
    }
    if (!extent.empty()) {
      std::stringstream ss(extent);
      std::string tok;
      std::vector<double> e;
      while (std::getline(ss, tok, ',')) {
        char* end = nullptr;
        const double x = std::strtod(tok.c_str(), &end);
        if (tok.empty() || *end != '\0' || !std::isfinite(x)) throw robus::UsageError("--extent: '" + tok + "' is not a number");
        e.push_back(x);
      }
      if (e.size() != 6 || e[0] == e[3] || e[1] == e[4] || e[2] == e[5])
        throw robus::UsageError("--extent: expected X0,Y0,Z0,X1,Y1,Z1 (mm) spanning a box, got '" + extent + "'");
      req.extent_mm = std::array<double, 6>{e[0], e[1], e[2], e[3], e[4], e[5]};
    }
    std::unique_ptr<robus::ProgressBar> bar;
    auto res = robus::volume::reconstruct(req, [&](std::size_t done, std::size_t total) {
      if (!bar) bar = std::make_unique<robus::ProgressBar>("compound", total);
      bar->set(done);
    });
    if (bar) bar->finish();
    if (!coverage.empty()) {
      robus::volume::Volume imaged;  // the volume's grid, the mask as its voxels
      imaged.size = res.volume.size;
      imaged.origin = res.volume.origin;
      imaged.spacing = res.volume.spacing;
      imaged.voxels = robus::volume::coverage_mask(res.volume);
      res.volume.accumulation = {};
      robus::io::write_image_file(coverage, robus::volume::volume_image(std::move(imaged)), cmd.force());
    }
    // The voxels go to the image (not copied); the geometry stays for the log and the report.
    robus::io::write_image_file(cmd.output(), robus::volume::volume_image(std::move(res.volume)), cmd.force());
    const auto& v = res.volume;
    robus::log::info(res.frames_inserted, " of ", res.frames_total, " frames inserted (", res.frames_skipped,
                     " without a valid ", res.image_frame, "To", res.reference_frame, ", ", res.frames_empty, " empty); volume ", v.size[0], "x",
                     v.size[1], "x", v.size[2], " at ", v.spacing[0], " mm, ", res.voxels_filled, " voxels filled",
                     res.holes_were_filled ? (" (" + std::to_string(res.holes_filled) + " by hole filling)") : std::string(),
                     res.shadows_excluded ? "; acoustic shadows left out: " : "",
                     res.shadows_excluded ? std::to_string(res.shadow_pixels) + " pixels, " : std::string(),
                     res.shadows_excluded ? std::to_string(std::lround(100 * res.shadow_share)) + " % of the footprint" : std::string());
    if (!report.empty()) {
      auto j = res.to_json();
      j["input"] = req.input;
      j["output"] = cmd.output();
      j["provenance"] = robus::provenance().to_json();
      robus::io::write_json_output(report, j, "compound-report", cmd.force());
    }
  });
}
