// The journal converted into a session by streaming: every sample arrives, pose dropouts become
// INVALID status entries, an interrupted conversion leaves no session and the journal as it was,
// and the chunked session datasets read back exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include <H5Cpp.h>

#include "core/errors.h"
#include "io/session.h"
#include "io/session_writer.h"
#include "record/journal.h"
#include "record/journal_to_session.h"
#include "test_support.h"

using namespace robus;
using namespace robus::record;

namespace {

std::string scratch(const std::string& name) { return (test::scratch_dir("record_streaming") / name).string(); }

constexpr int kWidth = 32, kHeight = 24;

std::uint8_t pixel(int frame, std::size_t i) { return static_cast<std::uint8_t>((i * 3 + static_cast<std::size_t>(frame) * 11) & 0xff); }

// Three seconds: poses at 100 Hz with the tracker silent over (1.0, 1.5) s and one pose sent
// invalid at 2.0 s, F/T at 1 kHz, images at 10 Hz (one of another size), two narration lines.
void write_exam_journal(const std::string& path) {
  JournalWriter j(path, {{"ft_force_sign", -1.0}}, {}, true);
  for (int k = 0; k < 3000; ++k) {
    const double t = k * 1e-3;
    if (k % 10 == 0) {
      const int pose = k / 10;
      if (!(pose > 100 && pose < 150)) {
        RawPose p;
        p.t_host = t;
        p.t_device = 1000.0 + t;
        p.valid = pose != 200;
        p.position = {100.0 + pose, 0.0, 300.0};  // mm
        j.add(p);
      }
    }
    RawWrench w;
    w.t_host = t;
    w.t_device = std::nan("");
    w.sequence = static_cast<std::uint32_t>(k);
    w.ft = {0.0, 0.0, -(5.0 + 0.001 * k), 0.0, 0.0, 0.0};
    j.add(w);
    if (k % 100 == 50) {
      RawImage img;
      img.t_host = t;
      img.t_device = t;
      img.spacing_x_m = img.spacing_y_m = 1e-4;
      const bool odd = k == 1550;
      img.width = odd ? 16 : kWidth;
      img.height = odd ? 16 : kHeight;
      img.pixels.resize(static_cast<std::size_t>(img.width * img.height));
      for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = pixel(k / 100, i);
      j.add(img);
    }
    if (k == 200) j.annotation(t, "liver sagittal: right lobe");
    if (k == 2500) j.annotation(t, "end");
  }
  j.stats({{"duration_s", 3.0}});
}

}  // namespace

TEST(RecordStreaming, EverySampleArrivesAndDropoutsBecomeInvalidEntries) {
  const auto journal = scratch("exam.journal");
  write_exam_journal(journal);
  const std::string before = test::read_file(journal);
  const auto out = scratch("exam.h5");
  const ConversionReport r = convert_journal(journal, out, true);
  EXPECT_EQ(test::read_file(journal), before);  // only read

  EXPECT_EQ(r.wrench_samples, 3000u);
  EXPECT_EQ(r.images, 29u);
  EXPECT_EQ(r.images_dropped_other_size, 1u);
  // 251 poses sent; the 0.5 s silence at 100 Hz is 49 INVALID entries; one pose came invalid.
  EXPECT_EQ(r.pose_dropout_entries, 49u);
  EXPECT_EQ(r.invalid_poses, 50u);
  EXPECT_EQ(r.pose_samples, 300u);
  EXPECT_TRUE(r.clean_stop);

  const io::Session s = io::read_session(out);
  ASSERT_TRUE(s.probe_pose && s.wrench && s.ultrasound);
  const auto& p = *s.probe_pose;
  ASSERT_EQ(p.size(), 300u);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const bool in_gap = p.t[i] > 1.0 + 1e-9 && p.t[i] < 1.5 - 1e-9;
    const bool sent_invalid = std::abs(p.t[i] - 2.0) < 1e-9;
    EXPECT_EQ(p.status[i], in_gap || sent_invalid ? 0 : 1) << "t = " << p.t[i];
    if (in_gap) {
      EXPECT_TRUE(std::isnan(p.t_device[i]));
    }
    if (i) {
      EXPECT_NEAR(p.t[i] - p.t[i - 1], 0.01, 1e-6);
    }
  }
  // mm -> m through the default calibration.
  EXPECT_NEAR(p.position[250].x(), (100.0 + 250) * 1e-3, 1e-12);
  // The force on the tissue (the sensor's reading negated), rotated by the identity pose.
  EXPECT_EQ(s.wrench->frame, "phantom");
  EXPECT_NEAR(s.wrench->force[1234].z(), 5.0 + 1.234, 1e-9);
  EXPECT_EQ(s.wrench->sequence[2999], 2999u);
  // Frames bit for bit; the odd-sized frame is gone.
  const auto& u = *s.ultrasound;
  ASSERT_EQ(u.width, kWidth);
  ASSERT_EQ(u.height, kHeight);
  ASSERT_EQ(u.size(), 29u);
  for (std::size_t f = 0; f < u.size(); ++f) {
    const int sent = static_cast<int>(f < 15 ? f : f + 1);
    for (std::size_t i = 0; i < static_cast<std::size_t>(kWidth * kHeight); ++i)
      ASSERT_EQ(u.frame(f)[i], pixel(sent, i)) << "frame " << f;
  }
  ASSERT_EQ(s.annotations.size(), 1u);
  EXPECT_NEAR(s.annotations[0].t_end - s.annotations[0].t_start, 2.3, 1e-9);
  EXPECT_EQ(s.metadata.at("conversion")["pose_dropout_entries"], 49);
}

TEST(RecordStreaming, AnInterruptedConversionLeavesNoSessionAndTheJournalAsItWas) {
  const auto journal = scratch("interrupted.journal");
  write_exam_journal(journal);
  const std::string before = test::read_file(journal);
  const auto out = scratch("interrupted.h5");
  std::filesystem::remove(out);
  ConversionOptions o;
  int polls = 0;
  o.interrupted = [&polls] { return ++polls > 1000; };
  EXPECT_THROW(convert_journal(journal, out, true, o), RuntimeFailure);
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_EQ(test::read_file(journal), before);
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(out).parent_path()))
    EXPECT_EQ(e.path().filename().string().find("interrupted.h5"), std::string::npos) << e.path();
  // Converted again, the journal gives the session an uninterrupted conversion gives.
  const auto again = convert_journal(journal, out, true);
  EXPECT_EQ(again.pose_samples, 300u);
  EXPECT_EQ(again.wrench_samples, 3000u);
  EXPECT_EQ(again.images, 29u);
}

TEST(RecordStreaming, ChunkedSessionDatasetsReadBackExactly) {
  // More samples than one chunk, and a last chunk half full.
  io::Session s;
  s.probe_pose = io::PoseStream{};
  s.ultrasound = io::UltrasoundStream{};
  auto& p = *s.probe_pose;
  for (int i = 0; i < 6000; ++i) {
    p.t.push_back(i * 1e-3);
    p.position.push_back({1e-3 * i, -2e-3 * i, 0.5});
    p.orientation.push_back(Eigen::Quaterniond(Eigen::AngleAxisd(1e-4 * i, Eigen::Vector3d::UnitY())));
    p.status.push_back(i % 97 == 0 ? 0 : 1);
  }
  auto& u = s.ultrasound.value();
  u.width = 8;
  u.height = 4;
  u.spacing_x_m = u.spacing_y_m = 2e-4;
  for (int f = 0; f < 5; ++f) {
    u.t.push_back(0.1 * f);
    for (int i = 0; i < 32; ++i) u.pixels.push_back(static_cast<std::uint8_t>(f * 32 + i));
  }
  const auto path = scratch("chunked.h5");
  io::SessionWriterOptions o;
  o.sample_rows_per_chunk = 4096;
  io::write_session(path, s, true);
  const io::Session back = io::read_session(path);
  ASSERT_EQ(back.probe_pose->size(), 6000u);
  EXPECT_EQ(back.probe_pose->status, p.status);
  EXPECT_DOUBLE_EQ(back.probe_pose->position[5999].y(), -2e-3 * 5999);
  EXPECT_DOUBLE_EQ(back.probe_pose->orientation[4097].w(), p.orientation[4097].w());
  EXPECT_EQ(back.ultrasound->pixels, u.pixels);
  EXPECT_TRUE(back.probe_pose->t_device.empty());  // optional columns stay absent

  // A writer refuses a time base that goes back, and leaves nothing behind.
  const auto bad = scratch("backwards.h5");
  std::filesystem::remove(bad);
  {
    io::SessionWriter w(bad, true, o);
    w.begin_wrench("phantom", {});
    w.add_wrench(1.0, 0.0, 0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    EXPECT_THROW(w.add_wrench(0.5, 0.0, 0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()), RuntimeFailure);
  }
  EXPECT_FALSE(std::filesystem::exists(bad));
}

TEST(RecordStreaming, ASessionWithoutPoseStatusReadsAsAllOk) {
  io::Session s;
  s.probe_pose = io::PoseStream{};
  for (int i = 0; i < 5; ++i) {
    s.probe_pose->t.push_back(0.1 * i);
    s.probe_pose->position.push_back({0.0, 0.0, 0.01 * i});
    s.probe_pose->orientation.push_back(Eigen::Quaterniond::Identity());
    s.probe_pose->status.push_back(i == 2 ? 0 : 1);
  }
  const auto path = scratch("no_status.h5");
  io::write_session(path, s, true);
  {
    // An older writer's file: the same, without /streams/probe_pose/status.
    H5::H5File f(path, H5F_ACC_RDWR);
    H5Ldelete(f.getId(), "streams/probe_pose/status", H5P_DEFAULT);
  }
  const io::Session back = io::read_session(path);
  EXPECT_EQ(back.probe_pose->status, std::vector<std::uint8_t>(5, 1));
}
