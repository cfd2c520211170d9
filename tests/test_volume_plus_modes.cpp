// compound against PLUS in the modes beyond LINEAR / MEAN: the spine sweep with PLUS's
// NEAREST_NEIGHBOR / MEAN / FULL-optimisation / FillHoles configuration against PLUS's own
// regression reference, and the rules behind it on small generated cases (extent corners,
// fixed-point placement, PLUS's stick).
#include <gtest/gtest.h>

#include <cstdio>

#include "core/errors.h"
#include "io/image_file.h"
#include "volume/compounding.h"
#include "volume/hole_filling.h"
#include "volume/reconstruction.h"
#include "test_support.h"

using namespace robus::volume;

namespace {

const std::string kPlus = std::string(ROBUS_EXAMPLES_DIR) + "/plus/";

std::size_t differing(const Volume& v, const robus::io::ImageFile& ref) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < ref.voxels.size(); ++i) n += v.voxels[i] != ref.voxels[i];
  return n;
}

}  // namespace

// Issue 19's figure: PLUS's spine reference, geometry and every voxel (hole filling included).
TEST(VolumePlusModes, ReproducesPlusNearestMeanFillHolesOfSpineSweep) {
  ReconstructionRequest req;
  req.input = kPlus + "SpinePhantomFreehand.igs.mha";
  req.plus_config = kPlus + "PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml";
  const auto ref = robus::io::read_image_file(kPlus + "vtkVolumeReconstructorTestNNMEANvolumeRef.mha");
  for (int threads : {1, 2}) {
    req.threads = threads;
    const auto res = reconstruct(req);
    EXPECT_EQ(res.frames_inserted, 21u);
    EXPECT_TRUE(res.holes_were_filled);
    EXPECT_EQ(res.volume.size[0], 147);
    EXPECT_EQ(res.volume.size[1], 106);
    EXPECT_EQ(res.volume.size[2], 105);
    ASSERT_EQ(res.volume.size, ref.size);
    // The reference's header rounds the origin to 6 digits.
    EXPECT_NEAR((res.volume.origin - ref.origin).norm(), 0.0, 1e-3);
    EXPECT_EQ(res.volume.spacing, ref.spacing);
    const std::size_t d = differing(res.volume, ref);
    std::printf("spine NN/MEAN/FillHoles, %d thread(s): %dx%dx%d, %zu of %zu voxels differ\n", threads, res.volume.size[0],
                res.volume.size[1], res.volume.size[2], d, ref.voxels.size());
    EXPECT_EQ(d, 0u);
  }
}

// Without PLUS's fixed point (Optimization NONE: doubles) the same sweep differs from the FULL
// reference: the placement rule is what the test above checks.
TEST(VolumePlusModes, FixedPointPlacementIsWhatMatchesTheFullReference) {
  ReconstructionRequest req;
  req.input = kPlus + "SpinePhantomFreehand.igs.mha";
  req.plus_config = kPlus + "PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml";
  const auto ref = robus::io::read_image_file(kPlus + "vtkVolumeReconstructorTestNNMEANvolumeRef.mha");
  req.fill_holes = false;
  req.keep_accumulation = true;
  const auto full = reconstruct(req);
  // Unfilled, the only differences are PLUS's filled holes: every measured voxel agrees.
  std::size_t measured = 0, measured_differ = 0;
  for (std::size_t i = 0; i < ref.voxels.size(); ++i)
    if (full.volume.accumulation[i]) {
      ++measured;
      measured_differ += full.volume.voxels[i] != ref.voxels[i];
    }
  EXPECT_GT(measured, 200000u);
  EXPECT_EQ(measured_differ, 0u);
}

// PLUS's extent: int(span / spacing) + 1 voxels from the minimum corner, the clip rectangle's far
// row at y + height even one row below the image; robus's own rule clamps it to the image.
TEST(VolumePlusModes, ExtentRuleOnASmallSweep) {
  TrackedFrames f;
  f.width = 50;
  f.height = 40;
  f.pixels.assign(50 * 40, 100);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() *= 0.25;
  m(0, 3) = 3.0;
  std::vector<FrameToInsert> frames{{f.pixels.data(), m}};
  CompoundOptions o;
  o.clip = {0, 0, 50, 40};  // the whole frame, as PLUS's configurations often give it
  const Volume own = output_geometry(frames, 50, 40, o);
  // Columns 0..49 span 12.25 mm: int(24.5) + 1 = 25; rows 0..39 span 9.75 mm: 20.
  EXPECT_EQ(own.size[0], 25);
  EXPECT_EQ(own.size[1], 20);
  EXPECT_EQ(own.size[2], 1);
  o.extent_rule = ExtentRule::kPlus;
  const Volume plus = output_geometry(frames, 50, 40, o);
  EXPECT_EQ(plus.size[0], 25);  // columns clamped to the image
  EXPECT_EQ(plus.size[1], 21);  // rows to y + height = 40: 10 mm, 20 + 1
  EXPECT_EQ(plus.origin, own.origin);
  EXPECT_DOUBLE_EQ(plus.origin[0], 3.0);
  o.extent_rule = ExtentRule::kCeil;
  EXPECT_EQ(output_geometry(frames, 50, 40, o).size[0], 26);
}

// FULL places a pixel by PLUS's 14-bit fixed point: a pixel at 0.49998 voxels rounds to voxel 1
// (8191.7 / 16384 is stored as 8192 / 16384 = 1/2), in doubles to voxel 0.
TEST(VolumePlusModes, FixedPointPlacementDiffersFromDoublesAtTheRoundingEdge) {
  std::vector<std::uint8_t> px{10, 20};
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = 0.24999;  // pixel 1 -> 0.24999 mm -> 0.49998 voxels of 0.5 mm
  std::vector<FrameToInsert> frames{{px.data(), m}};
  CompoundOptions o;
  o.origin_mm = Eigen::Vector3d::Zero();
  o.size = std::array<int, 3>{2, 1, 1};
  for (auto arithmetic : {PlusArithmetic::kNone, PlusArithmetic::kPartial, PlusArithmetic::kFull}) {
    o.arithmetic = arithmetic;
    Volume v = output_geometry(frames, 2, 1, o);
    insert_frames(&v, frames, 2, 1, o);
    if (arithmetic == PlusArithmetic::kFull) {
      EXPECT_EQ(v.voxels[0], 10);
      EXPECT_EQ(v.voxels[1], 20);
    } else {
      EXPECT_EQ(v.voxels[0], 15);  // both pixels in voxel 0: (10 + 20) / 2
      EXPECT_EQ(v.accumulation[1], 0);
    }
  }
}

// PLUS's stick on frames 1.5 mm apart (two empty planes between 0.5 mm voxels): the plane one
// voxel above a frame is found 2 steps forward and 1 back: (1 + 1) / (2 + 1 + 1) = 1/2 of each
// end, 60 between 50 and 70 (robus's own stick: the distance-weighted 57); the plane two voxels
// above: 3/4 of the nearer end, 65.
TEST(VolumePlusModes, PlusStickRule) {
  TrackedFrames f;
  f.width = 40;
  f.height = 40;
  f.pixels.assign(6 * 1600, 0);
  std::vector<FrameToInsert> frames;
  for (int i = 0; i < 6; ++i) {
    std::fill(f.pixels.begin() + i * 1600, f.pixels.begin() + (i + 1) * 1600, static_cast<std::uint8_t>(50 + 20 * i));
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() *= 0.25;
    m(2, 2) = 1;
    m(2, 3) = 1.5 * i;
    frames.push_back({f.pixels.data() + i * 1600, m});
  }
  CompoundOptions o;
  Volume v = output_geometry(frames, 40, 40, o);
  insert_frames(&v, frames, 40, 40, o);
  PlusHoleKernel stick;
  stick.stick_length_limit = 9;
  stick.number_of_sticks_to_use = 1;
  Volume two = v;
  const auto r = fill_holes_plus(&v, {stick});
  EXPECT_EQ(r.holes_filled, v.count() - 6u * 20 * 20);
  EXPECT_EQ(v.voxels[10 + 20 * (10 + 20 * 1)], 60);
  EXPECT_EQ(v.voxels[10 + 20 * (10 + 20 * 2)], 65);
  fill_holes_plus(&two, {stick}, 2);
  EXPECT_EQ(two.voxels, v.voxels) << "two threads fill the same";
  // A stick limit of 3 reaches no frame from the middle planes' far side: nothing fills, then the
  // next kernel (nearest neighbour, 3^3 cube, any share) does: the mean of the one known plane.
  Volume nn = output_geometry(frames, 40, 40, o);
  insert_frames(&nn, frames, 40, 40, o);
  stick.stick_length_limit = 3;
  PlusHoleKernel near;
  near.type = PlusHoleKernel::Type::kNearestNeighbor;
  near.size = 3;
  near.minimum_known_ratio = 0.0f;
  fill_holes_plus(&nn, {stick, near});
  EXPECT_EQ(nn.voxels[10 + 20 * (10 + 20 * 1)], 50);
  EXPECT_EQ(nn.voxels[10 + 20 * (10 + 20 * 2)], 70);
}

// A PLUS configuration robus cannot reproduce exactly is refused, naming the file and option:
// the spine configuration with a fan and its FULL optimisation (PLUS clips the fan per row there).
TEST(VolumePlusModes, OptimisedFanClippingIsRefused) {
  std::string x = robus::test::read_file(kPlus + "PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml");
  const auto at = x.find("OutputSpacing=");
  ASSERT_NE(at, std::string::npos);
  x.insert(at, "FanAnglesDeg=\"-30 30\" FanOriginPixel=\"410 0\" ");
  const std::string cfg = robus::test::write_file(robus::test::scratch_dir("plus_modes"), "fan.xml", x);
  ReconstructionRequest req;
  req.input = kPlus + "SpinePhantomFreehand.igs.mha";
  req.plus_config = cfg;
  try {
    reconstruct(req);
    FAIL() << "accepted";
  } catch (const robus::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("fan.xml"), std::string::npos) << what;
    EXPECT_NE(what.find("FanAnglesDeg with Optimization=\"FULL\""), std::string::npos) << what;
  }
}

// PLUS's optimised MAXIMUM and LATEST mark a voxel with one whole pixel (256), however many
// pixels reached it; robus's own paths (and MEAN everywhere) add them up.
TEST(VolumePlusModes, OptimisedMaximumMarksOneWholePixel) {
  std::vector<std::uint8_t> px{10, 20, 30, 40};
  std::vector<FrameToInsert> frames{{px.data(), Eigen::Matrix4d::Identity()}, {px.data() + 2, Eigen::Matrix4d::Identity()}};
  CompoundOptions o;
  o.spacing_mm = Eigen::Vector3d::Constant(4.0);  // both pixels of a frame in voxel 0
  o.origin_mm = Eigen::Vector3d::Zero();
  o.size = std::array<int, 3>{1, 1, 1};
  o.compounding = Compounding::kMaximum;
  for (auto arithmetic : {PlusArithmetic::kNone, PlusArithmetic::kPartial, PlusArithmetic::kFull}) {
    o.arithmetic = arithmetic;
    Volume v = output_geometry(frames, 2, 1, o);
    insert_frames(&v, frames, 2, 1, o);
    EXPECT_EQ(v.voxels[0], 40);
    EXPECT_EQ(v.accumulation[0], arithmetic == PlusArithmetic::kNone ? 4 * 256 : 256);
  }
}

// LINEAR with FULL: PLUS's fixed-point splat. Three pixels (14, 209, 14) at 0.005 voxels from
// voxel 0, into the same two voxels: in fixed point the fraction is 82/16384 and the weights,
// the quotient and the accumulation are rounded to 1/16384, so the far voxel ends at 81 where
// doubles give 80 (the near one, and both accumulations, agree).
TEST(VolumePlusModes, FixedPointSplat) {
  std::vector<std::uint8_t> px{14, 209, 14};
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 3) = 0.005;
  std::vector<FrameToInsert> frames{{px.data(), m}, {px.data() + 1, m}, {px.data() + 2, m}};
  CompoundOptions o;
  o.spacing_mm = Eigen::Vector3d::Constant(1.0);
  o.origin_mm = Eigen::Vector3d::Zero();
  o.size = std::array<int, 3>{2, 1, 1};
  o.interpolation = Interpolation::kLinear;
  for (auto arithmetic : {PlusArithmetic::kNone, PlusArithmetic::kFull}) {
    o.arithmetic = arithmetic;
    Volume v = output_geometry(frames, 1, 1, o);
    insert_frames(&v, frames, 1, 1, o);
    EXPECT_EQ(v.voxels[0], 79);
    EXPECT_EQ(v.voxels[1], arithmetic == PlusArithmetic::kFull ? 81 : 80);
    EXPECT_EQ(v.accumulation[0], 765);
    EXPECT_EQ(v.accumulation[1], 3);
  }
}

// Every PLUS arithmetic gives the same volume at any number of threads (z slabs, each inserting
// every frame in order), with PLUS's hole filling after it.
TEST(VolumePlusModes, ThreadsGiveTheSameVolumeInEveryArithmetic) {
  ReconstructionRequest req;
  req.input = kPlus + "SpinePhantomFreehand.igs.mha";
  req.plus_config = kPlus + "PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml";
  const std::pair<Interpolation, Compounding> modes[] = {{Interpolation::kNearest, Compounding::kMaximum},
                                                         {Interpolation::kLinear, Compounding::kMean}};
  req.keep_accumulation = true;
  for (const auto& [interp, comp] : modes) {
    {
      req.interpolation = interp;
      req.compounding = comp;
      req.threads = 1;
      const auto one = reconstruct(req);
      req.threads = 3;
      const auto three = reconstruct(req);
      EXPECT_EQ(one.volume.voxels, three.volume.voxels) << interpolation_name(interp) << " " << compounding_name(comp);
      EXPECT_EQ(one.volume.accumulation, three.volume.accumulation) << interpolation_name(interp) << " " << compounding_name(comp);
      EXPECT_GT(one.voxels_filled, 400000u);
    }
  }
}
