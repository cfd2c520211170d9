// sync-frames' streamed .h5 output (volume::write_synced_session: the frames copied from the input
// file a run at a time) against the session the in-memory path writes (the whole input read,
// synchronised, and written with io::write_session, as sync-frames did before it streamed): every
// dataset bit for bit, on a seeded session with tracker dropouts, a wrench, narration and metadata.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "core/errors.h"
#include "io/session.h"
#include "io/session_writer.h"
#include "session_fixture.h"
#include "test_support.h"
#include "volume/frame_sync.h"

namespace robus::volume {
namespace {

const std::string& dir() {
  static const std::string d = test::scratch_dir("volume_synced_session").string();
  return d;
}

// The shared small session (tests/session_fixture.h) with 7 frames at 7 Hz and the tracker out
// at 0.425 s and 0.433 s, on either side of frame 3.
std::string make_input() {
  io::Session s = test::small_session(7);
  s.probe_pose->status[51] = s.probe_pose->status[52] = 0;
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
  // Frame 3 (0.4286 s) lies between the two INVALID poses: no pose; every other frame has one
  // (frame 0 at 0 s is pose 0's time; the INVALID pose 7 at 0.058 s is next to no frame).
  EXPECT_EQ(sync.frames_total, 7u);
  EXPECT_EQ(sync.invalid_neighbour, 1u);
  EXPECT_EQ(sync.out_of_range, 0u);
  EXPECT_EQ(sync.frames_valid, 6u);
  const nlohmann::json frame_sync = {{"source", input}, {"counts", sync.to_json()}};
  const std::string streamed = dir() + "/streamed.h5", in_memory = dir() + "/in-memory.h5";
  // 3 frames per read: the copy crosses read windows, and the last one is short.
  write_synced_session(session, input, sync, frame_sync, streamed, true, 3);
  write_in_memory(input, frame_sync, in_memory);

  const io::Session a = io::read_session(streamed), b = io::read_session(in_memory);
  const io::Session original = io::read_session(input);
  ASSERT_TRUE(a.ultrasound && b.ultrasound && a.probe_pose && b.probe_pose && a.wrench && b.wrench);
  EXPECT_EQ(a.ultrasound->pixels, original.ultrasound->pixels);
  EXPECT_EQ(a.ultrasound->pixels, b.ultrasound->pixels);
  EXPECT_EQ(a.ultrasound->t, b.ultrasound->t);
  EXPECT_EQ(a.ultrasound->width, 64);
  EXPECT_EQ(a.ultrasound->spacing_x_m, b.ultrasound->spacing_x_m);
  EXPECT_EQ(a.ultrasound->spacing_y_m, b.ultrasound->spacing_y_m);
  EXPECT_EQ(a.ultrasound->image_to_probe, b.ultrasound->image_to_probe);
  const auto& pa = *a.probe_pose;
  const auto& pb = *b.probe_pose;
  ASSERT_EQ(pa.size(), 7u);
  EXPECT_EQ(pa.t, pb.t);
  EXPECT_EQ(pa.status, pb.status);
  EXPECT_EQ(pa.status[3], 0);
  EXPECT_EQ(pa.frame, pb.frame);
  for (std::size_t i = 0; i < pa.size(); ++i) {
    EXPECT_EQ(std::memcmp(pa.position[i].data(), pb.position[i].data(), sizeof(double) * 3), 0) << i;
    EXPECT_EQ(std::memcmp(pa.orientation[i].coeffs().data(), pb.orientation[i].coeffs().data(), sizeof(double) * 4), 0) << i;
    if (pa.status[i]) {
      // One pose per image, at the image time: x = 1.2 m/s * t to well under a micrometre.
      EXPECT_NEAR(pa.position[i].x(), 1.2 * pa.t[i], 1e-9) << i;
    }
  }
  EXPECT_EQ(a.wrench->t, b.wrench->t);
  ASSERT_EQ(a.wrench->size(), 1000u);
  for (std::size_t i = 0; i < a.wrench->size(); ++i) {
    EXPECT_EQ(a.wrench->force[i], b.wrench->force[i]);
    EXPECT_EQ(a.wrench->torque[i], b.wrench->torque[i]);
  }
  ASSERT_EQ(a.annotations.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) EXPECT_EQ(a.annotations[i].text, b.annotations[i].text);
  EXPECT_EQ(a.metadata, b.metadata);
  EXPECT_EQ(a.metadata.at("frame_sync").at("counts").at("frames_valid"), 6);
}

TEST(VolumeSyncedSession, AFrameListOutOfRangeIsRefusedNamingTheFile) {
  const std::string input = dir() + "/input.h5";
  if (!std::ifstream(input)) make_input();
  try {
    io::frames_from_session(input, {0, 1, 7});
    FAIL() << "frame 7 of 7 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("input.h5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("frame 7 requested, the session has 7 frames"), std::string::npos) << e.what();
  }
}

// trim-scan copies no frames of a session without images: the file is then not opened for them.
TEST(VolumeSyncedSession, AnEmptyFrameListOpensNoFrames) {
  io::Session s = test::small_session();
  s.ultrasound.reset();
  const std::string path = dir() + "/no-images.h5";
  io::write_session(path, s, true);
  EXPECT_NO_THROW(io::frames_from_session(path, {}));
  EXPECT_THROW(io::frames_from_session(path, {0}), InputError);
}

}  // namespace
}  // namespace robus::volume
