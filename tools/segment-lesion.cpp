// segment-lesion: a seeded 3-D segmentation of a lesion in a compounded volume, its mask, its
// measurements (mask and bounding-box volume, equivalent diameter, centroid) and an MPR picture.
#include <sstream>

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/provenance.h"
#include "core/errors.h"
#include "core/log.h"
#include "io/image_file.h"
#include "io/json_schema.h"
#include "volume/lesion_segmentation.h"

namespace {

std::vector<double> parse_list(const std::string& option, const std::string& text, std::size_t n) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    char* end = nullptr;
    const double x = std::strtod(tok.c_str(), &end);
    if (tok.empty() || *end != '\0' || !std::isfinite(x)) throw robus::UsageError(option + ": '" + tok + "' is not a number");
    v.push_back(x);
  }
  if (v.size() != n) throw robus::UsageError(option + ": expected " + std::to_string(n) + " comma-separated numbers, got '" + text + "'");
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  robus::Command cmd("segment-lesion", "Seeded 3-D lesion segmentation in a volume: mask, measurements, MPR picture.");
  std::string input, seed, roi, report, mpr;
  robus::volume::LesionSegmentationOptions options;
  cmd.cli().add_option("VOLUME", input, "Volume (.mha or .nrrd, mm)")->required();
  cmd.add_output("Mask on the ROI grid: .mha or .nrrd (1 = lesion)");
  cmd.cli().add_option("--seed", seed, "Seed point X,Y,Z in the volume's physical coordinates (mm)")->required();
  cmd.cli().add_option("--roi", roi, "Region of interest X0,Y0,Z0,X1,Y1,Z1 (mm); default a cube of --roi-half-size around the seed");
  cmd.cli().add_option("--roi-half-size", options.roi_half_size_mm, "Half size of the default ROI cube (mm)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd.cli().add_option("--smoothing", options.smoothing_sigma_mm, "Gaussian sigma of the speckle smoothing (mm)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  std::string polarity = "auto";
  cmd.cli().add_option("--polarity", polarity, "bright (echogenic), dark (cyst, hypoechoic) or auto")
      ->capture_default_str()->check(CLI::IsMember({"auto", "bright", "dark"}));
  std::string boundary = "radial";
  cmd.cli().add_option("--boundary", boundary,
                       "radial: the edge along rays from the grown region's centre (a border echo's crest, else the half-level); "
                       "grown: the grown region as it is")
      ->capture_default_str()->check(CLI::IsMember({"radial", "grown"}));
  cmd.cli().add_flag("--not-imaged-ok", options.not_imaged_ok,
                     "A seed where the volume holds no ultrasound (the sweep did not image the lesion) is a result: "
                     "the report says imaged: false, the mask is empty, the MPR shows the volume at the seed; exit 0");
  std::string coverage;
  cmd.cli().add_option("--coverage", coverage,
                       "Coverage mask of the volume (compound --coverage; same grid): voxels it marks imaged at grey 0 "
                       "(a cyst's fluid in MEAN) are fluid, not missing ultrasound");
  cmd.cli().add_option("--report", report, "Measurements JSON (- for stdout)");
  cmd.cli().add_option("--mpr", mpr, "PNG of three orthogonal slices with the contour");

  return cmd.main(argc, argv, [&] {
    robus::io::image_output_format(cmd.output());  // refuse a wrong extension before the work
    robus::check_output_writable(cmd.output(), cmd.force());
    if (!report.empty()) robus::check_output_writable(report, cmd.force());
    if (!mpr.empty()) {
      if (robus::file_extension(mpr) != "png") throw robus::UsageError(mpr + ": --mpr must end in .png");
      robus::check_output_writable(mpr, cmd.force());
    }
    options.polarity = polarity == "bright" ? robus::volume::LesionPolarity::kBright
                       : polarity == "dark"  ? robus::volume::LesionPolarity::kDark
                                             : robus::volume::LesionPolarity::kAuto;
    options.boundary = boundary == "grown" ? robus::volume::LesionSegmentationOptions::Boundary::kGrown
                                           : robus::volume::LesionSegmentationOptions::Boundary::kRadial;
    const auto s = parse_list("--seed", seed, 3);
    options.seed_mm = {s[0], s[1], s[2]};
    if (!roi.empty()) {
      const auto r = parse_list("--roi", roi, 6);
      options.roi_mm = std::array<double, 6>{std::min(r[0], r[3]), std::min(r[1], r[4]), std::min(r[2], r[5]),
                                             std::max(r[0], r[3]), std::max(r[1], r[4]), std::max(r[2], r[5])};
    }
    const auto volume = robus::io::read_image_file(input);
    robus::io::ImageFile imaged;
    if (!coverage.empty()) {
      imaged = robus::io::read_image_file(coverage);
      options.coverage = &imaged;
      options.coverage_path = coverage;
    }
    const auto seg = robus::volume::segment_lesion(volume, options);
    if (seg.imaged && seg.voxels == 0) throw robus::RuntimeFailure("segmentation is empty");
    robus::io::ImageFile mask = seg.grid;  // the ROI's grid: same spacing and axes as the volume
    mask.voxels = seg.mask;
    mask.fields.clear();
    mask.fields.emplace_back("AnatomicalOrientation", "RAI");
    mask.fields.emplace_back("RobusTool", robus::provenance().tool + " " + robus::provenance().version);
    robus::io::write_image_file(cmd.output(), mask, cmd.force());
    if (!mpr.empty()) robus::volume::write_mpr_png(mpr, volume, seg, options, cmd.force());
    if (seg.grown_region == "seed ball")
      robus::log::warn(
          "every threshold's region leaked out of the ROI (the lesion touches something as bright or as dark "
          "as itself): the boundary was found along rays from the seed; the report says grown_region \"seed ball\"");
    if (!seg.imaged)
      robus::log::warn("the volume holds no ultrasound at the seed (", s[0], ", ", s[1], ", ", s[2],
                       ") mm: the lesion was not imaged; the report says so");
    else
    robus::log::info("lesion: ", seg.mask_volume_cm3, " cm3 (", seg.voxels, " voxels), bounding box ", seg.bbox_volume_cm3,
                     " cm3, equivalent diameter ", seg.equivalent_diameter_mm, " mm, centroid (", seg.centroid_mm[0], ", ",
                     seg.centroid_mm[1], ", ", seg.centroid_mm[2], ") mm",
                     seg.touches_roi_boundary ? " -- WARNING: the region reaches the ROI boundary (leak?)" : "");
    if (!report.empty()) {
      auto j = seg.to_json();
      j["input"] = input;
      j["seed_mm"] = {s[0], s[1], s[2]};
      j["provenance"] = robus::provenance().to_json();
      robus::io::write_json_output(report, j, "segment-lesion-report", cmd.force());
    }
  });
}
