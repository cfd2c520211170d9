// sync-frames' streamed .h5 output (volume::write_synced_session: the frames copied from the input
// file a run at a time) against the session the in-memory path writes (the whole input read,
// synchronised, and written with io::write_session, as sync-frames did before it streamed): every
// dataset bit for bit, on a seeded generated session with a tracker dropout, a wrench, narration
// and metadata.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>

#include "core/errors.h"
#include "io/session.h"
#include "io/session_writer.h"
#include "test_support.h"
#include "volume/frame_sync.h"

namespace robus::volume {
namespace {

const std::string& dir() {
  static const std::string d = test::scratch_dir("volume_synced_session").string();
  return d;
}

// 90 frames of 40x30 noise at 30 Hz (each frame its own seeded pattern), poses at 120 Hz sweeping
// 30 mm along x and turning about z, INVALID for 0.1 s from 1.2 s, a 1 kHz wrench.
std::string make_input() {
  io::Session s;
  std::mt19937 random(20);
  std::uniform_int_distribution<int> byte(0, 255);
  io::UltrasoundStream us;
  us.width = 40;
  us.height = 30;
  us.spacing_x_m = 2e-4;
  us.spacing_y_m = 3e-4;
  us.image_to_probe(0, 3) = -0.004;
  for (int i = 0; i < 90; ++i) {
    us.t.push_back(0.005 + i / 30.0);
    for (int p = 0; p < us.width * us.height; ++p) us.pixels.push_back(static_cast<std::uint8_t>(byte(random)));
  }
  io::PoseStream pose;
  for (int i = 0; i < 360; ++i) {
    const double t = i / 120.0;
    pose.t.push_back(t);
    pose.position.emplace_back(0.01 * t, 0.002, 0.05);
    pose.orientation.emplace_back(Eigen::AngleAxisd(0.2 * t, Eigen::Vector3d::UnitZ()));
    pose.status.push_back(t >= 1.2 && t < 1.3 ? 0 : 1);
  }
  io::WrenchStream wrench;
  for (int i = 0; i < 3000; ++i) {
    wrench.t.push_back(i / 1000.0);
    wrench.force.emplace_back(0.1, -0.2, 5.0 + std::sin(i * 0.01));
    wrench.torque.emplace_back(0.01, 0.0, -0.01);
  }
  s.ultrasound = us;
  s.probe_pose = pose;
  s.wrench = wrench;
  s.annotations = {{0.5, 1.5, "liver", "sagittal", "the liver, sagittal"}};
  s.metadata["calibration"] = {{"probe", "test"}};
  const std::string path = dir() + "/input.h5";
  io::write_session(path, s, true);
  return path;
}

// sync-frames' .h5 output as it was written before it streamed: everything in memory.
void write_in_memory(const std::string& input, const nlohmann::json& frame_sync, const std::string& output) {
  io::SessionRequirements req;
  req.ultrasound = req.probe_pose = true;
  const io::Session session = io::read_session(input, req);
  const FrameSyncResult sync = sync_session(session, input, {});
  io::Session out = session_from_tracked(sync.frames, "Phantom");
  out.ultrasound = session.ultrasound;
  out.wrench = session.wrench;
  out.annotations = session.annotations;
  out.metadata = session.metadata;
  out.metadata["frame_sync"] = frame_sync;
  io::write_session(output, out, true);
}

TEST(VolumeSyncedSession, StreamedOutputEqualsTheInMemoryOneDatasetForDataset) {
  const std::string input = make_input();
  io::SessionRequirements req;
  req.ultrasound = req.probe_pose = true;
  req.skip_pixels = true;
  const io::Session session = io::read_session(input, req);
  ASSERT_TRUE(session.ultrasound->pixels.empty());
  const FrameSyncResult sync = sync_session(session, input, {});
  // The dropout from 1.2 s to 1.3 s (poses 144..155 INVALID): the frames between the valid poses
  // at 1.1917 s and 1.3 s (at 1.205, 1.238 and 1.272 s) have no pose; every other frame has one.
  EXPECT_EQ(sync.frames_total, 90u);
  EXPECT_EQ(sync.invalid_neighbour, 3u);
  EXPECT_EQ(sync.out_of_range, 0u);
  EXPECT_EQ(sync.frames_valid, 87u);
  const nlohmann::json frame_sync = {{"source", input}, {"counts", sync.to_json()}};
  const std::string streamed = dir() + "/streamed.h5", in_memory = dir() + "/in-memory.h5";
  // 7 frames per read: the copy crosses many read windows, and the last one is short.
  write_synced_session(session, input, sync, frame_sync, streamed, true, 7);
  write_in_memory(input, frame_sync, in_memory);

  const io::Session a = io::read_session(streamed), b = io::read_session(in_memory);
  const io::Session original = io::read_session(input);
  ASSERT_TRUE(a.ultrasound && b.ultrasound && a.probe_pose && b.probe_pose && a.wrench && b.wrench);
  EXPECT_EQ(a.ultrasound->pixels, original.ultrasound->pixels);
  EXPECT_EQ(a.ultrasound->pixels, b.ultrasound->pixels);
  EXPECT_EQ(a.ultrasound->t, b.ultrasound->t);
  EXPECT_EQ(a.ultrasound->width, 40);
  EXPECT_EQ(a.ultrasound->spacing_x_m, b.ultrasound->spacing_x_m);
  EXPECT_EQ(a.ultrasound->spacing_y_m, b.ultrasound->spacing_y_m);
  EXPECT_EQ(a.ultrasound->image_to_probe, b.ultrasound->image_to_probe);
  const auto& pa = *a.probe_pose;
  const auto& pb = *b.probe_pose;
  ASSERT_EQ(pa.size(), 90u);
  EXPECT_EQ(pa.t, pb.t);
  EXPECT_EQ(pa.status, pb.status);
  EXPECT_EQ(pa.frame, pb.frame);
  for (std::size_t i = 0; i < pa.size(); ++i) {
    EXPECT_EQ(std::memcmp(pa.position[i].data(), pb.position[i].data(), sizeof(double) * 3), 0) << i;
    EXPECT_EQ(std::memcmp(pa.orientation[i].coeffs().data(), pb.orientation[i].coeffs().data(), sizeof(double) * 4), 0) << i;
    if (pa.status[i]) {
      // One pose per image, at the image time: x = 10 mm/s * t to well under a micrometre.
      EXPECT_NEAR(pa.position[i].x(), 0.01 * pa.t[i], 1e-9) << i;
    }
  }
  EXPECT_EQ(a.wrench->t, b.wrench->t);
  ASSERT_EQ(a.wrench->size(), 3000u);
  for (std::size_t i = 0; i < a.wrench->size(); ++i) {
    EXPECT_EQ(a.wrench->force[i], b.wrench->force[i]);
    EXPECT_EQ(a.wrench->torque[i], b.wrench->torque[i]);
  }
  ASSERT_EQ(a.annotations.size(), 1u);
  EXPECT_EQ(a.annotations[0].text, b.annotations[0].text);
  EXPECT_EQ(a.metadata, b.metadata);
  EXPECT_EQ(a.metadata.at("frame_sync").at("counts").at("frames_valid"), 87);
}

TEST(VolumeSyncedSession, AFrameListOutOfRangeIsRefusedNamingTheFile) {
  const std::string input = dir() + "/input.h5";
  if (!std::ifstream(input)) make_input();
  try {
    io::frames_from_session(input, {0, 1, 90});
    FAIL() << "frame 90 of 90 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("input.h5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("frame 90 requested, the session has 90 frames"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace robus::volume
