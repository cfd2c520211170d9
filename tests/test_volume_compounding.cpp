// compound against PLUS's own reconstruction of a real freehand sweep, thread independence,
// compounding modes and hole filling on generated sweeps (fixed seed).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "io/image_file.h"
#include "test_support.h"
#include "volume/compounding.h"
#include "volume/hole_filling.h"
#include "volume/reconstruction.h"

using namespace robus::volume;

namespace {

const std::string kPlus = std::string(ROBUS_EXAMPLES_DIR) + "/plus/";

struct Agreement {
  double coverage = 0;     // share of the reference's non-zero voxels we fill
  double mad = 0;          // mean |difference| over voxels both fill
  std::size_t both = 0, reference_nonzero = 0, exact = 0;
};

// Compare in physical coordinates (both volumes axis-aligned with equal spacing).
Agreement compare(const Volume& ours, const robus::io::ImageFile& ref) {
  Agreement a;
  double sum = 0;
  for (int z = 0; z < ref.size[2]; ++z)
    for (int y = 0; y < ref.size[1]; ++y)
      for (int x = 0; x < ref.size[0]; ++x) {
        const std::uint8_t r = ref.voxels[x + ref.size[0] * (y + static_cast<std::size_t>(ref.size[1]) * z)];
        if (!r) continue;
        ++a.reference_nonzero;
        const Eigen::Vector3d p = ref.origin + Eigen::Vector3d(x * ref.spacing[0], y * ref.spacing[1], z * ref.spacing[2]);
        const Eigen::Vector3d q = (p - ours.origin).cwiseQuotient(ours.spacing);
        const int i = static_cast<int>(std::lround(q[0])), j = static_cast<int>(std::lround(q[1])), k = static_cast<int>(std::lround(q[2]));
        if (i < 0 || j < 0 || k < 0 || i >= ours.size[0] || j >= ours.size[1] || k >= ours.size[2]) continue;
        const std::uint8_t o = ours.voxels[i + ours.size[0] * (j + static_cast<std::size_t>(ours.size[1]) * k)];
        if (!o) continue;
        ++a.both;
        a.exact += o == r;
        sum += std::abs(int(o) - int(r));
      }
  a.coverage = a.reference_nonzero ? double(a.both) / a.reference_nonzero : 0;
  a.mad = a.both ? sum / a.both : 1e9;
  return a;
}

// A generated sweep: frames of a smooth pattern plus noise, probe translating and rocking.
struct Sweep {
  TrackedFrames frames;
  std::vector<FrameToInsert> insert;
};

Sweep make_sweep(int w, int h, int n, unsigned seed) {
  Sweep s;
  auto& f = s.frames;
  f.width = w;
  f.height = h;
  f.pixels.resize(static_cast<std::size_t>(w) * h * n);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-20, 20);
  for (int i = 0; i < n; ++i) {
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) {
        const int v = 128 + static_cast<int>(60 * std::sin(0.05 * c + 0.1 * i) * std::cos(0.07 * r)) + noise(rng);
        f.pixels[(static_cast<std::size_t>(i) * h + r) * w + c] = static_cast<std::uint8_t>(std::clamp(v, 1, 255));
      }
    f.t.push_back(0.1 * i);
    // 0.2 mm pixels; probe moves 0.4 mm per frame along z and rocks by up to 10 degrees.
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    const double a = 0.17 * std::sin(0.2 * i);
    m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix() * 0.2;
    m(2, 3) = 0.4 * i;
    s.insert.push_back({f.frame(static_cast<std::size_t>(i)), m});
  }
  return s;
}

Volume run(const Sweep& s, CompoundOptions o) {
  Volume v = output_geometry(s.insert, s.frames.width, s.frames.height, o);
  insert_frames(&v, s.insert, s.frames.width, s.frames.height, o);
  return v;
}

}  // namespace

// Figure 1 of issue 7: the N-wire freehand sweep with its PLUS configuration, against the volume
// PLUS reconstructed from it (LINEAR, MEAN, 0.5 mm, clip rectangle).
TEST(VolumeCompounding, ReproducesPlusReconstructionOfNwireSweep) {
  ReconstructionRequest req;
  req.input = kPlus + "NwirePhantomFreehand.igs.mha";
  req.plus_config = kPlus + "PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml";
  const auto res = reconstruct(req);
  EXPECT_EQ(res.frames_inserted, 97u);
  const auto ref = robus::io::read_image_file(kPlus + "NwirePhantomFreehandReconstructed.mha");
  // Same automatic geometry as PLUS.
  EXPECT_EQ(res.volume.size[0], ref.size[0]);
  EXPECT_EQ(res.volume.size[1], ref.size[1]);
  EXPECT_EQ(res.volume.size[2], ref.size[2]);
  EXPECT_NEAR((res.volume.origin - ref.origin).norm(), 0.0, 1e-3);
  const Agreement a = compare(res.volume, ref);
  std::printf("N-wire: reference non-empty %zu, both %zu, coverage %.6f, MAD %.6f grey, exact %zu (%.4f)\n",
              a.reference_nonzero, a.both, a.coverage, a.mad, a.exact, double(a.exact) / std::max<std::size_t>(1, a.both));
  EXPECT_GE(a.coverage, 0.995);
  EXPECT_LE(a.mad, 1.0);
  // Voxel-exact: the whole grid, empty voxels included, equals PLUS's.
  ASSERT_EQ(res.volume.voxels.size(), ref.voxels.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < ref.voxels.size(); ++i) differ += res.volume.voxels[i] != ref.voxels[i];
  EXPECT_EQ(differ, 0u);
}

TEST(VolumeCompounding, TwoThreadsGiveTheSameVolumeAsOne) {
  const Sweep s = make_sweep(160, 120, 40, 7);
  for (auto interp : {Interpolation::kNearest, Interpolation::kLinear})
    for (auto comp : {Compounding::kMean, Compounding::kMaximum, Compounding::kLatest}) {
      CompoundOptions o;
      o.spacing_mm = Eigen::Vector3d::Constant(0.5);
      o.interpolation = interp;
      o.compounding = comp;
      const Volume one = run(s, o);
      o.threads = 2;
      const Volume two = run(s, o);
      o.threads = 3;
      const Volume three = run(s, o);
      ASSERT_EQ(one.voxels.size(), two.voxels.size());
      std::size_t diff2 = 0, diff3 = 0, filled = 0;
      for (std::size_t i = 0; i < one.voxels.size(); ++i) {
        diff2 += one.voxels[i] != two.voxels[i] || one.accumulation[i] != two.accumulation[i];
        diff3 += one.voxels[i] != three.voxels[i] || one.accumulation[i] != three.accumulation[i];
        filled += one.accumulation[i] > 0;
      }
      EXPECT_EQ(diff2, 0u) << interpolation_name(interp) << " " << compounding_name(comp);
      EXPECT_EQ(diff3, 0u) << interpolation_name(interp) << " " << compounding_name(comp);
      EXPECT_GT(filled, one.voxels.size() / 10);
    }
}

TEST(VolumeCompounding, VectorAndPortableCodeGiveTheSameVolume) {
  const Sweep s = make_sweep(160, 120, 30, 9);
  for (auto interp : {Interpolation::kNearest, Interpolation::kLinear})
    for (auto comp : {Compounding::kMean, Compounding::kMaximum, Compounding::kLatest}) {
      CompoundOptions o;
      o.interpolation = interp;
      o.compounding = comp;
      set_vector_instructions(false);
      const Volume portable = run(s, o);
      set_vector_instructions(true);
      const Volume vector = run(s, o);
      EXPECT_EQ(portable.voxels, vector.voxels) << interpolation_name(interp) << " " << compounding_name(comp);
      EXPECT_EQ(portable.accumulation, vector.accumulation) << interpolation_name(interp) << " " << compounding_name(comp);
    }
}

TEST(VolumeCompounding, MeanMaxLatestOnOverlappingConstantFrames) {
  // Two identical poses: frame A all 100, frame B all 200 -> mean 150, max 200, latest 200.
  TrackedFrames f;
  f.width = 50;
  f.height = 40;
  f.pixels.assign(50 * 40, 100);
  f.pixels.resize(2 * 50 * 40, 200);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() *= 0.25;
  std::vector<FrameToInsert> frames{{f.pixels.data(), m}, {f.pixels.data() + 2000, m}};
  for (auto [comp, expected] : {std::pair{Compounding::kMean, 150}, {Compounding::kMaximum, 200}, {Compounding::kLatest, 200}}) {
    CompoundOptions o;
    o.compounding = comp;
    Volume v = output_geometry(frames, 50, 40, o);
    insert_frames(&v, frames, 50, 40, o);
    std::size_t n = 0, wrong = 0;
    for (std::size_t i = 0; i < v.voxels.size(); ++i)
      if (v.accumulation[i]) {
        ++n;
        // PLUS's nearest-neighbour mean is a running integer mean that truncates at every
        // insertion: 4 pixels of 100 then 4 of 200 end at 149, 1 + 1 at 150.
        wrong += comp == Compounding::kMean ? (v.voxels[i] < expected - 1 || v.voxels[i] > expected) : v.voxels[i] != expected;
      }
    // Pixel centres 0..49 x 0..39 at 0.25 mm span 12.25 x 9.75 mm: 25 x 20 voxels of 0.5 mm
    // (PLUS's extent: int(span / spacing) + 1), all on one plane.
    EXPECT_EQ(v.size[0], 25);
    EXPECT_EQ(v.size[1], 20);
    EXPECT_EQ(v.size[2], 1);
    EXPECT_EQ(n, 25u * 20u) << compounding_name(comp);
    EXPECT_EQ(wrong, 0u) << compounding_name(comp);
  }
}

TEST(VolumeCompounding, ClipRectangleLimitsTheVolume) {
  const Sweep s = make_sweep(160, 120, 10, 3);
  CompoundOptions o;
  o.clip = {20, 10, 60, 50};
  const Volume v = output_geometry(s.insert, 160, 120, o);
  // Clipped width 60 px * 0.2 mm = 12 mm (x, rocked by <= 10 deg); height 50 px = 10 mm in y.
  EXPECT_NEAR(v.size[1], 10.0 / 0.5 + 1, 1.0);
  EXPECT_LE(v.size[0], 12.0 / 0.5 + 2);
  EXPECT_GE(v.size[0], 12.0 * std::cos(0.17) / 0.5 - 1);
}

TEST(VolumeHoleFilling, StickAndGaussianFillGapsBetweenSparseFrames) {
  // Frames 1.5 mm apart into 0.5 mm voxels leave two empty planes between frames.
  TrackedFrames f;
  f.width = 40;
  f.height = 40;
  std::vector<FrameToInsert> frames;
  f.pixels.assign(6 * 1600, 0);
  for (int i = 0; i < 6; ++i) {
    std::fill(f.pixels.begin() + i * 1600, f.pixels.begin() + (i + 1) * 1600, static_cast<std::uint8_t>(50 + 20 * i));
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() *= 0.25;
    m(2, 2) = 1;
    m(2, 3) = 1.5 * i;
    frames.push_back({f.pixels.data() + i * 1600, m});
  }
  for (auto kernel : {HoleKernel::kStick, HoleKernel::kGaussian}) {
    CompoundOptions o;
    Volume v = output_geometry(frames, 40, 40, o);
    insert_frames(&v, frames, 40, 40, o);
    const std::size_t before = filled_voxels(v);
    HoleFillingOptions h;
    h.kernel = kernel;
    h.size = 7;
    h.stdev = 1.5;
    h.minimum_known_ratio = 0.1;
    const auto r = fill_holes(&v, h);
    EXPECT_EQ(before, 6u * 20 * 20);  // 16 planes, frames on every third
    EXPECT_EQ(filled_voxels(v), v.count()) << "all gaps between frames filled";
    EXPECT_EQ(r.holes_filled, v.count() - before);
    Volume again = output_geometry(frames, 40, 40, o);
    insert_frames(&again, frames, 40, 40, o);
    h.threads = 2;
    fill_holes(&again, h);
    EXPECT_EQ(again.voxels, v.voxels) << "two threads fill the same";
    if (kernel == HoleKernel::kStick) {
      // Plane z=1 lies between frames 0 (50) and 1 (70), a third of the way: 56.7 -> 57.
      EXPECT_EQ(v.voxels[10 + 20 * (10 + 20 * 1)], 57);
      EXPECT_EQ(v.voxels[10 + 20 * (10 + 20 * 2)], 63);
    }
  }
}
