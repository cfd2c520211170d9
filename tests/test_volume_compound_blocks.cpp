// compound in bounded memory (issue 19, memory; issue 20, streaming): the volume compounded a
// block of z planes at a time, and from a session whose images are read a batch at a time,
// is the whole-volume pass's volume voxel for voxel, in every mode, with every hole filling.
#include <gtest/gtest.h>

#include <filesystem>

#include "io/session.h"
#include "volume/frame_sync.h"
#include "volume/plus_config.h"
#include "volume/reconstruction.h"
#include "volume/tracked_frames.h"
#include "test_support.h"

using namespace robus::volume;

namespace {

const std::string kPlus = std::string(ROBUS_EXAMPLES_DIR) + "/plus/";

struct Case {
  Interpolation interpolation;
  Compounding compounding;
};
const Case kCases[] = {{Interpolation::kNearest, Compounding::kMean},    {Interpolation::kNearest, Compounding::kMaximum},
                       {Interpolation::kNearest, Compounding::kLatest},  {Interpolation::kLinear, Compounding::kMean},
                       {Interpolation::kLinear, Compounding::kMaximum},  {Interpolation::kLinear, Compounding::kLatest}};

// Every voxel, accumulation and count of two reconstructions agree.
void expect_same(const ReconstructionResult& whole, const ReconstructionResult& blocks, const std::string& what) {
  EXPECT_EQ(whole.volume.size, blocks.volume.size) << what;
  EXPECT_EQ(whole.volume.origin, blocks.volume.origin) << what;
  std::size_t voxels_differ = 0, accumulation_differ = 0;
  ASSERT_EQ(whole.volume.voxels.size(), blocks.volume.voxels.size()) << what;
  ASSERT_EQ(whole.volume.accumulation.size(), blocks.volume.accumulation.size()) << what;
  for (std::size_t i = 0; i < whole.volume.voxels.size(); ++i) {
    voxels_differ += whole.volume.voxels[i] != blocks.volume.voxels[i];
    accumulation_differ += whole.volume.accumulation[i] != blocks.volume.accumulation[i];
  }
  EXPECT_EQ(voxels_differ, 0u) << what;
  EXPECT_EQ(accumulation_differ, 0u) << what;
  EXPECT_EQ(whole.voxels_filled, blocks.voxels_filled) << what;
  EXPECT_EQ(whole.holes_filled, blocks.holes_filled) << what;
}

}  // namespace

// The spine sweep (21 frames of 820x616) with PLUS's NN/MEAN/FillHoles configuration (its
// kernel list) and robus's stick and gaussian kernels, each mode, at 1 mm (the test's time):
// blocks of 5 planes (narrower than the stick's reach of 8) at two threads against one block.
TEST(VolumeCompoundBlocks, BlocksOfPlanesGiveTheWholeVolume) {
  ReconstructionRequest req;
  req.input = kPlus + "SpinePhantomFreehand.igs.mha";
  req.plus_config = kPlus + "PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml";
  req.keep_accumulation = true;
  req.spacing_mm = 1.0;
  const std::optional<HoleKernel> kernels[] = {std::nullopt, HoleKernel::kStick, HoleKernel::kGaussian};
  for (const Case& c : kCases)
    for (const auto& kernel : kernels) {
      req.interpolation = c.interpolation;
      req.compounding = c.compounding;
      req.hole_kernel = kernel;
      req.threads = 1;
      req.block_planes = 0;
      const auto whole = reconstruct(req);
      EXPECT_GT(whole.volume.size[2], 40);
      EXPECT_GT(whole.voxels_filled, 20000u);
      EXPECT_GT(whole.holes_filled, 100u);
      for (int threads : {2}) {
        req.threads = threads;
        req.block_planes = 5;
        const std::string what = std::string(interpolation_name(c.interpolation)) + " " + compounding_name(c.compounding) +
                                 " kernel " + (kernel ? std::to_string(static_cast<int>(*kernel)) : "PLUS") + " threads " +
                                 std::to_string(threads);
        expect_same(whole, reconstruct(req), what);
      }
    }
}

// Without hole filling blocks need no halo; the result keeps no accumulation unless asked.
TEST(VolumeCompoundBlocks, BlocksWithoutHoleFillingAndWithoutAccumulation) {
  ReconstructionRequest req;
  req.input = kPlus + "NwirePhantomFreehand.igs.mha";
  req.plus_config = kPlus + "PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml";
  const auto whole = reconstruct(req);
  EXPECT_TRUE(whole.volume.accumulation.empty());
  req.block_planes = 3;
  const auto blocks = reconstruct(req);
  EXPECT_EQ(whole.volume.voxels, blocks.volume.voxels);
  EXPECT_EQ(whole.voxels_filled, blocks.voxels_filled);
  EXPECT_GT(whole.voxels_filled, 100000u);
}

// A session's images read a batch at a time (FrameImages) are the ones read whole, and the
// session compounds alike in one block and in blocks of 4 planes.
TEST(VolumeCompoundBlocks, StreamsTheImagesOfASession) {
  const auto dir = robus::test::scratch_dir("VolumeCompoundBlocks");
  const TrackedFrames sequence = read_plus_sequence(kPlus + "SpinePhantomFreehand.igs.mha");
  FrameSyncOptions sync;
  auto tracked = sync_sequence(sequence, sync).frames;
  for (const auto& [name, m] : read_plus_config(kPlus + "PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml").transforms)
    if (!tracked.transforms.count(name)) tracked.static_transforms[name] = m;
  const std::string path = (dir / "spine.h5").string();
  robus::io::write_session(path, session_from_tracked(tracked, "Reference"), true);

  const TrackedFrames whole = read_tracked_frames(path);
  const TrackedFrames poses = read_tracked_poses(path);
  EXPECT_TRUE(poses.pixels.empty());
  ASSERT_EQ(poses.size(), 21u);
  FrameImages images(poses);
  EXPECT_TRUE(images.streamed());
  const std::vector<std::size_t> picked{3, 4, 5, 11, 0};
  const auto& px = images.load(picked);
  ASSERT_EQ(px.size(), picked.size());
  const std::size_t frame_px = static_cast<std::size_t>(whole.width) * whole.height;
  for (std::size_t k = 0; k < picked.size(); ++k)
    EXPECT_TRUE(std::equal(px[k], px[k] + frame_px, whole.frame(picked[k]))) << "frame " << picked[k];

  ReconstructionRequest req;
  req.input = path;
  req.spacing_mm = 1.0;
  req.fill_holes = true;
  req.keep_accumulation = true;
  const auto one = reconstruct(req);
  EXPECT_EQ(one.frames_inserted, 21u);
  EXPECT_GT(one.voxels_filled, 50000u);
  req.block_planes = 4;
  expect_same(one, reconstruct(req), "session, blocks of 4 planes");
}
