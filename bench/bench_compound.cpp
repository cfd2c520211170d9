// compound throughput (Google Benchmark): frames/s inserting the 97 real 820x616 frames of
// PLUS's N-wire freehand sweep (examples/plus) into a 0.5 mm volume, whole frames (no clip),
// MEAN compounding; nearest and linear, with and without stick hole filling (the filling time
// is counted against the frames), one and two threads. items_per_second = frames/s; the volume
// (1.5 M voxels) is allocated once and cleared before each pass.
// PLUS's reconstructor on this machine (one thread, same frames and spacing): nearest 326,
// nearest + stick hole filling 105, linear 46 frames/s.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>

#include "volume/compounding.h"
#include "volume/hole_filling.h"
#include "volume/plus_config.h"
#include "volume/tracked_frames.h"

namespace rv = robus::volume;

namespace {

struct Fixture {
  rv::TrackedFrames tracked;
  rv::FrameSelection selection;
  rv::Volume geometry;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    const std::string dir = std::string(ROBUS_SOURCE_DIR) + "/examples/plus/";
    x.tracked = rv::read_plus_sequence(dir + "NwirePhantomFreehand.igs.mha");
    const auto cfg = rv::read_plus_config(dir + "PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml");
    for (const auto& [name, m] : cfg.transforms) x.tracked.static_transforms[name] = m;
    x.selection = rv::select_frames(x.tracked, "Image", "Reference");
    rv::CompoundOptions o;
    o.spacing_mm = Eigen::Vector3d::Constant(0.5);
    x.geometry = rv::output_geometry(x.selection.frames, x.tracked.width, x.tracked.height, o);
    return x;
  }();
  return f;
}

void BM_Compound(benchmark::State& state, rv::Interpolation interpolation, bool fill) {
  const Fixture& f = fixture();
  rv::CompoundOptions o;
  o.spacing_mm = Eigen::Vector3d::Constant(0.5);
  o.interpolation = interpolation;
  o.compounding = rv::Compounding::kMean;
  o.threads = static_cast<int>(state.range(0));
  rv::HoleFillingOptions h;
  h.kernel = rv::HoleKernel::kStick;
  h.threads = o.threads;
  std::size_t filled = 0;
  // One volume, cleared before every pass: the time is the insertion (and filling), not the
  // operating system handing out fresh pages (expensive on this virtual machine).
  rv::Volume v = f.geometry;
  v.voxels.assign(v.count(), 0);
  v.accumulation.assign(v.count(), 0);
  for (auto _ : state) {
    std::fill(v.voxels.begin(), v.voxels.end(), 0);
    std::fill(v.accumulation.begin(), v.accumulation.end(), 0);
    rv::insert_frames(&v, f.selection.frames, f.tracked.width, f.tracked.height, o);
    if (fill) rv::fill_holes(&v, h);
    filled = rv::filled_voxels(v);
    benchmark::DoNotOptimize(v.voxels.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * f.selection.frames.size()));
  state.counters["voxels"] = static_cast<double>(f.geometry.count());
  state.counters["filled"] = static_cast<double>(filled);
}

}  // namespace

BENCHMARK_CAPTURE(BM_Compound, nearest, rv::Interpolation::kNearest, false)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Compound, nearest_stick_fill, rv::Interpolation::kNearest, true)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Compound, linear, rv::Interpolation::kLinear, false)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Compound, linear_stick_fill, rv::Interpolation::kLinear, true)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
