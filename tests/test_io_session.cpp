// Session HDF5 round trip and the reader's refusals of malformed files.
#include <gtest/gtest.h>

#include <H5Cpp.h>

#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "session_fixture.h"
#include "test_support.h"
#include "io/hdf5_util.h"
#include "io/session.h"

namespace fs = std::filesystem;
using namespace robus;

namespace {

const fs::path& temp_dir() { return test::scratch_dir("session"); }

void expect_input_error(const std::string& path, const std::string& fragment,
                        const io::SessionRequirements& req = {}) {
  try {
    io::read_session(path, req);
    FAIL() << "expected an InputError for " << path;
  } catch (const InputError& e) {
    EXPECT_EQ(e.code(), ExitCode::kBadInput);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(Session, RoundTripKeepsEveryStream) {
  const auto path = (temp_dir() / "roundtrip.h5").string();
  const io::Session s = test::small_session();
  io::write_session(path, s, /*force=*/true);
  const io::Session r = io::read_session(path);
  ASSERT_TRUE(r.probe_pose && r.wrench && r.ultrasound && r.joint_state && r.commands);
  EXPECT_EQ(r.probe_pose->t, s.probe_pose->t);
  EXPECT_EQ(r.probe_pose->status, s.probe_pose->status);
  for (std::size_t i = 0; i < s.probe_pose->size(); ++i) {
    EXPECT_EQ(r.probe_pose->position[i], s.probe_pose->position[i]);
    EXPECT_EQ(r.probe_pose->orientation[i].coeffs(), s.probe_pose->orientation[i].coeffs());
  }
  EXPECT_EQ(r.wrench->force.back(), s.wrench->force.back());
  EXPECT_EQ(r.ultrasound->pixels, s.ultrasound->pixels);
  EXPECT_EQ(r.ultrasound->width, 64);
  EXPECT_EQ(r.ultrasound->height, 48);
  EXPECT_DOUBLE_EQ(r.ultrasound->spacing_y_m, 3e-4);
  EXPECT_DOUBLE_EQ(r.ultrasound->image_to_probe(0, 3), -0.0064);
  EXPECT_EQ(r.joint_state->q, s.joint_state->q);
  EXPECT_EQ(r.commands->channels.at("tau_command"), s.commands->channels.at("tau_command"));
  EXPECT_EQ(r.commands->units.at("tau_command"), "N m");
  ASSERT_EQ(r.annotations.size(), 2u);
  EXPECT_EQ(r.annotations[0].organ, "liver");
  EXPECT_EQ(r.annotations[0].text, "right lobe, looking for lesions");
  EXPECT_DOUBLE_EQ(r.annotations[1].t_end, 4.0);
  EXPECT_EQ(r.metadata.at("calibration")["sensor_to_probe"][2], 3);
  EXPECT_FALSE(r.provenance.tool.empty());

  int w = 0, h = 0;
  const auto frames = io::read_frames(path, {4, 1}, &w, &h);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_TRUE(std::equal(frames[0].begin(), frames[0].end(), s.ultrasound->frame(4)));
  EXPECT_TRUE(std::equal(frames[1].begin(), frames[1].end(), s.ultrasound->frame(1)));
}

TEST(Session, SkipPixelsReadsOnlyTheShape) {
  const auto path = (temp_dir() / "skip.h5").string();
  io::write_session(path, test::small_session(), true);
  io::SessionRequirements req;
  req.skip_pixels = true;
  const auto r = io::read_session(path, req);
  EXPECT_TRUE(r.ultrasound->pixels.empty());
  EXPECT_EQ(r.ultrasound->size(), 5u);
}

TEST(Session, RefusesToOverwriteWithoutForceAndWritesNothingInvalid) {
  const auto path = (temp_dir() / "noforce.h5").string();
  io::write_session(path, test::small_session(), true);
  EXPECT_THROW(io::write_session(path, test::small_session(), false), UsageError);
  auto bad = test::small_session();
  bad.wrench->t[10] = bad.wrench->t[9] - 1.0;  // time goes backwards
  const auto bad_path = (temp_dir() / "bad_written.h5").string();
  EXPECT_THROW(io::write_session(bad_path, bad, true), RuntimeFailure);
  EXPECT_FALSE(fs::exists(bad_path));
  for (const auto& entry : fs::directory_iterator(temp_dir()))
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
}

TEST(Session, MissingRequiredStreamIsNamed) {
  const auto path = (temp_dir() / "nowrench.h5").string();
  auto s = test::small_session();
  s.wrench.reset();
  io::write_session(path, s, true);
  io::SessionRequirements req;
  req.wrench = true;
  expect_input_error(path, "/streams/wrench: missing", req);
}

TEST(Session, MissingDatasetAndWrongShapeAreNamed) {
  const auto path = (temp_dir() / "broken.h5").string();
  io::write_session(path, test::small_session(), true);
  {
    H5::H5File f(path, H5F_ACC_RDWR);
    f.unlink("streams/wrench/torque");
  }
  expect_input_error(path, "/streams/wrench/torque: missing");
  {
    H5::H5File f(path, H5F_ACC_RDWR);
    H5::Group g = f.openGroup("streams/wrench");
    io::h5::write_f64(g, "torque", std::vector<double>(2000, 0.0), {1000, 2});
  }
  expect_input_error(path, "/streams/wrench/torque: dimension 1 is 2, expected 3");
}

TEST(Session, WrongFormatOrVersionIsRefused) {
  const auto path = (temp_dir() / "version.h5").string();
  io::write_session(path, test::small_session(), true);
  {
    H5::H5File f(path, H5F_ACC_RDWR);
    H5::Group root = f.openGroup("/");
    io::h5::set_attr(root, "format_version", "2.0");
  }
  expect_input_error(path, "format version 2.0 is not supported");
  {
    H5::H5File f(path, H5F_ACC_RDWR);
    H5::Group root = f.openGroup("/");
    io::h5::set_attr(root, "format", "something-else");
  }
  expect_input_error(path, "not a robus session");
}

TEST(Session, TruncatedAndNonHdf5FilesAreRefused) {
  H5::Exception::dontPrint();
  const auto path = (temp_dir() / "full.h5").string();
  io::write_session(path, test::small_session(40), true);
  const auto size = fs::file_size(path);
  for (double frac : {0.5, 0.9, 0.02}) {
    const auto cut = (temp_dir() / ("cut" + std::to_string(frac) + ".h5")).string();
    fs::copy_file(path, cut, fs::copy_options::overwrite_existing);
    fs::resize_file(cut, static_cast<std::uintmax_t>(size * frac));
    EXPECT_THROW(io::read_session(cut), InputError) << frac;
  }
  const auto text = (temp_dir() / "text.h5").string();
  std::ofstream(text) << "t,fx,fy,fz\n0,1,2,3\n";
  expect_input_error(text, "not an HDF5 file");
  expect_input_error((temp_dir() / "absent.h5").string(), "no such file");
}
