// A long synthetic session for the memory benchmarks of the tools that read sessions frame by
// frame (scripts/bench-session-memory.sh): MINUTES of B-mode-like frames at FPS, WIDTHxHEIGHT,
// 0.1 mm pixels, with the probe pose sampled at every image time (as sync-frames writes it),
// the probe sweeping 60 mm back and forth along the phantom's z every 30 s. The frames are
// written one at a time (HDF5 hyperslabs into the chunked, compressed frames dataset that the
// session writer creates), so the generator itself never holds more than one frame.
// Usage: bench_make_long_session OUT.h5 [MINUTES=10] [FPS=30] [WIDTH=640] [HEIGHT=480]
#include <H5Cpp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "io/session.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT.h5 [MINUTES=10] [FPS=30] [WIDTH=640] [HEIGHT=480]\n", argv[0]);
    return 2;
  }
  const std::string path = argv[1];
  const double minutes = argc > 2 ? std::atof(argv[2]) : 10.0;
  const double fps = argc > 3 ? std::atof(argv[3]) : 30.0;
  const int width = argc > 4 ? std::atoi(argv[4]) : 640, height = argc > 5 ? std::atoi(argv[5]) : 480;
  const auto frames = static_cast<std::size_t>(std::llround(minutes * 60.0 * fps));
  if (!(frames > 0 && width > 0 && height > 0)) {
    std::fprintf(stderr, "%s: nothing to write\n", argv[0]);
    return 2;
  }
  robus::io::Session s;
  robus::io::PoseStream pose;
  robus::io::UltrasoundStream us;
  us.width = width;
  us.height = height;
  us.spacing_x_m = us.spacing_y_m = 1e-4;
  // Image columns along the phantom's x, rows along y; the probe moves along z.
  us.image_to_probe = Eigen::Matrix4d::Identity();
  for (std::size_t i = 0; i < frames; ++i) {
    const double t = static_cast<double>(i) / fps;
    pose.t.push_back(t);
    pose.position.emplace_back(0.0, 0.0, 0.03 * std::sin(2.0 * M_PI * t / 30.0));
    pose.orientation.push_back(Eigen::Quaterniond::Identity());
    pose.status.push_back(1);
  }
  // The session writer writes the first frame; the rest are appended below.
  us.t = {0.0};
  us.pixels.assign(static_cast<std::size_t>(width) * height, 0);
  s.probe_pose = pose;
  s.ultrasound = us;
  robus::io::write_session(path, s, true);

  H5::H5File file(path, H5F_ACC_RDWR);
  H5::DataSet t_ds = file.openDataSet("streams/ultrasound/t");
  H5::DataSet f_ds = file.openDataSet("streams/ultrasound/frames");
  const hsize_t t_dims[1] = {frames};
  t_ds.extend(t_dims);
  std::vector<double> t(frames);
  for (std::size_t i = 0; i < frames; ++i) t[i] = pose.t[i];
  t_ds.write(t.data(), H5::PredType::NATIVE_DOUBLE);
  const hsize_t f_dims[3] = {frames, static_cast<hsize_t>(height), static_cast<hsize_t>(width)};
  f_ds.extend(f_dims);
  std::vector<std::uint8_t> frame(static_cast<std::size_t>(width) * height);
  const hsize_t count[3] = {1, static_cast<hsize_t>(height), static_cast<hsize_t>(width)};
  H5::DataSpace memory(3, count);
  std::uint32_t state = 12345;
  for (std::size_t i = 0; i < frames; ++i) {
    // Tissue-like texture (layers and blobs that move with the probe) with speckle noise.
    const double z = pose.position[i].z() * 1000.0;
    std::vector<double> layer(static_cast<std::size_t>(height)), blob(static_cast<std::size_t>(width));
    for (int y = 0; y < height; ++y) layer[static_cast<std::size_t>(y)] = 90.0 + 40.0 * std::sin(0.05 * y + 0.2 * z);
    for (int x = 0; x < width; ++x) blob[static_cast<std::size_t>(x)] = 30.0 * std::cos(0.03 * x - 0.1 * z);
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        state = state * 1664525u + 1013904223u;
        const double tissue = layer[static_cast<std::size_t>(y)] + blob[static_cast<std::size_t>(x)];
        frame[static_cast<std::size_t>(y) * width + x] =
            static_cast<std::uint8_t>(std::clamp(tissue + static_cast<double>(state >> 28), 0.0, 255.0));
      }
    H5::DataSpace space = f_ds.getSpace();
    const hsize_t start[3] = {i, 0, 0};
    space.selectHyperslab(H5S_SELECT_SET, count, start);
    f_ds.write(frame.data(), H5::PredType::NATIVE_UINT8, memory, space);
  }
  std::fprintf(stderr, "%s: %zu frames of %dx%d (%.1f min at %.0f Hz)\n", path.c_str(), frames, width, height, minutes, fps);
  return 0;
}
