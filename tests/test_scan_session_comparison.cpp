// compare-sessions on two synthetic sessions with a known answer: a "freehand" session (an
// annotated pancreas transverse pass, then a liver sagittal pass, poses at 100 Hz, a wrench)
// and a "robot" session whose frames sit 1.1 mm off the freehand track, except two planted
// frames near freehand frames 12 and 26 (and decoys closer still, but out of contact or
// without a pose). The images are 9 x 8 pixels, which Pillow's (and DHasher's) 9 x 8 resize
// leaves unchanged, so each frame's dHash is chosen bit by bit: the Hamming distances, and
// with them the normalised matrix and the reductions, are exact by construction. They are
// chosen to give the paper's 72.7 % and 66.7 %.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/errors.h"
#include "core/provenance.h"
#include "image/dhash.h"
#include "io/json_schema.h"
#include "io/session.h"
#include "scan/session_comparison.h"
#include "test_support.h"

using namespace robus;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr int kFrames = 40;
constexpr double kSpacing = 0.5e-3;

image::Hash64 bits(std::initializer_list<int> set) {
  image::Hash64 h = 0;
  for (int b : set) h |= image::Hash64{1} << b;
  return h;
}
// F1 = A, F2 = B (11 bits apart), S1 = 3 bits from A, S2 = 4 bits from B:
//   d(F1,S1) = 3, d(F1,S2) = 11 -> (11 - 3) / 11 = 72.7 %;  d(F2,S2) = 4, d(F2,S1) = 12 -> 66.7 %.
const image::Hash64 kA = 0;
const image::Hash64 kB = bits({0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
const image::Hash64 kS1 = bits({0, 20, 21});
const image::Hash64 kS2 = bits({2, 3, 4, 5, 6, 7, 8, 9, 10, 30, 31});

// A 9 x 8 image whose dHash is h: bit k (k = row * 8 + col, the first bit the most significant)
// says whether pixel col + 1 of the row is brighter than pixel col.
std::vector<std::uint8_t> image_with_hash(image::Hash64 h) {
  std::vector<std::uint8_t> px(9 * 8);
  for (int r = 0; r < 8; ++r) {
    int v = 128;
    px[r * 9] = static_cast<std::uint8_t>(v);
    for (int c = 0; c < 8; ++c) {
      const bool up = (h >> (63 - (r * 8 + c))) & 1U;
      v += up ? 10 : -10;
      px[r * 9 + c + 1] = static_cast<std::uint8_t>(v);
    }
  }
  return px;
}

// Image x along probe x, image y (depth) along probe -z, the image's left edge at probe x = -W/2.
Eigen::Matrix4d calibration(double shift_x = 0.0) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  m(0, 0) = 1.0;
  m(1, 2) = 1.0;
  m(2, 1) = -1.0;
  m(0, 3) = -4.5 * kSpacing + shift_x;
  m(3, 3) = 1.0;
  return m;
}

Eigen::Quaterniond plane_orientation(double t) {
  // Pancreas transverse until t = 1.95 s, then the probe turned 90 deg for the liver.
  return t < 1.955 ? Eigen::Quaterniond::Identity()
                   : Eigen::Quaterniond(Eigen::AngleAxisd(90 * kDeg, Eigen::Vector3d::UnitZ()));
}

void add_frame(io::UltrasoundStream& u, double t, image::Hash64 h) {
  u.t.push_back(t);
  const auto px = image_with_hash(h);
  u.pixels.insert(u.pixels.end(), px.begin(), px.end());
}

io::UltrasoundStream empty_stream() {
  io::UltrasoundStream u;
  u.width = 9;
  u.height = 8;
  u.spacing_x_m = u.spacing_y_m = kSpacing;
  u.image_to_probe = calibration();
  return u;
}

// Frames at t = 0.1 i, the probe at x = 2 mm * i; frame 12 shows A, frame 26 shows B, every
// other frame a seeded random image.
io::Session freehand_session() {
  io::Session s;
  s.probe_pose = io::PoseStream{};
  for (int k = 0; k <= 400; ++k) {
    const double t = 0.01 * k;
    s.probe_pose->t.push_back(t);
    s.probe_pose->position.push_back({0.02 * t, 0.0, 0.0});
    s.probe_pose->orientation.push_back(plane_orientation(t));
    s.probe_pose->status.push_back(1);
  }
  s.wrench = io::WrenchStream{};
  for (int k = 0; k <= 400; ++k) {
    s.wrench->t.push_back(0.01 * k);
    s.wrench->force.push_back({0.0, 0.0, -12.0});
    s.wrench->torque.push_back(Eigen::Vector3d::Zero());
  }
  s.ultrasound = empty_stream();
  std::mt19937_64 rng(11);
  for (int i = 0; i < kFrames; ++i) add_frame(*s.ultrasound, 0.1 * i, i == 12 ? kA : i == 26 ? kB : rng());
  s.annotations.push_back({0.0, 1.95, "pancreas", "transverse", "pancreas head to tail"});
  s.annotations.push_back({2.0, 3.95, "liver", "sagittal", "right lobe"});
  s.annotations.push_back({3.96, 3.97, "right_kidney", "sagittal", ""});
  s.annotations.push_back({3.98, 3.99, "left_kidney", "sagittal", ""});
  return s;
}

struct Planted {
  std::size_t freehand, robot;
  Eigen::Vector3d offset;   // m, in the phantom frame
  Eigen::Quaterniond turn;  // in the probe frame
};
const Planted kPancreas{12, 7, {0.3e-3, 0.0, 0.0}, Eigen::Quaterniond(Eigen::AngleAxisd(1.0 * kDeg, Eigen::Vector3d::UnitZ()))};
const Planted kLiver{26, 30, {0.0, 0.4e-3, 0.0}, Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * kDeg, Eigen::Vector3d::UnitX()))};

// One pose per frame (a tracked session), at t = 0.1 k + 0.05: x = 2 mm * k + 1 mm, y = 0.5 mm
// (1.118 mm from the nearest freehand frames). Frames 7 and 30 are planted near freehand frames 12
// and 26; decoys at exactly those freehand poses: frame 8 (|F| = 0.5 N) and frame 9 (invalid pose).
io::Session robot_session() {
  io::Session s;
  s.probe_pose = io::PoseStream{};
  s.wrench = io::WrenchStream{};
  s.ultrasound = empty_stream();
  std::mt19937_64 rng(23);
  auto freehand_pose = [](std::size_t i) {
    const double t = 0.1 * static_cast<double>(i);
    return std::make_pair(Eigen::Vector3d(0.02 * t, 0.0, 0.0), plane_orientation(t));
  };
  for (int k = 0; k < kFrames; ++k) {
    const double t = 0.1 * k + 0.05;
    Eigen::Vector3d p(0.002 * k + 0.001, 0.0005, 0.0);
    Eigen::Quaterniond q = plane_orientation(t - 0.05);
    image::Hash64 h = rng();
    std::uint8_t status = 1;
    for (const Planted* pl : {&kPancreas, &kLiver}) {
      if (static_cast<std::size_t>(k) != pl->robot) continue;
      const auto [fp, fq] = freehand_pose(pl->freehand);
      p = fp + pl->offset;
      q = fq * pl->turn;
      h = pl == &kPancreas ? kS1 : kS2;
    }
    if (k == 8) std::tie(p, q) = freehand_pose(kPancreas.freehand);
    if (k == 9) {
      std::tie(p, q) = freehand_pose(kLiver.freehand);
      status = 0;
    }
    s.probe_pose->t.push_back(t);
    s.probe_pose->position.push_back(p);
    s.probe_pose->orientation.push_back(q);
    s.probe_pose->status.push_back(status);
    add_frame(*s.ultrasound, t, h);
  }
  for (int k = 0; k <= 410; ++k) {
    const double t = 0.01 * k;
    s.wrench->t.push_back(t);
    const bool lifted = t > 0.79 && t < 0.91;  // around robot frame 8 (t = 0.85)
    s.wrench->force.push_back({0.0, lifted ? 0.5 : 15.0, 0.0});
    s.wrench->torque.push_back(Eigen::Vector3d::Zero());
  }
  return s;
}

std::vector<scan::ViewSpec> specs(std::initializer_list<const char*> texts) {
  std::vector<scan::ViewSpec> v;
  for (const char* t : texts) v.push_back(scan::parse_view_spec(t));
  return v;
}

// The image-centre pose, computed here independently of the library.
Eigen::Vector3d image_centre(const Eigen::Vector3d& p, const Eigen::Quaterniond& q, const Eigen::Matrix4d& cal) {
  const Eigen::Vector4d c(4.0 * kSpacing, 3.5 * kSpacing, 0.0, 1.0);
  return p + q * (cal * c).head<3>();
}

template <typename F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

}  // namespace

TEST(SessionComparison, PlantedImagesHaveTheChosenHashes) {
  // The premise of the exact figures below: a 9 x 8 image is its own 9 x 8 resize.
  for (image::Hash64 h : {kA, kB, kS1, kS2, image::Hash64{0x0123456789abcdefULL}}) {
    const auto px = image_with_hash(h);
    const cv::Mat m(8, 9, CV_8UC1, const_cast<std::uint8_t*>(px.data()));
    EXPECT_EQ(image::to_hex(image::dhash(m)), image::to_hex(h));
  }
  EXPECT_EQ(image::hamming(kA, kB), 11);
  EXPECT_EQ(image::hamming(kA, kS1), 3);
  EXPECT_EQ(image::hamming(kA, kS2), 11);
  EXPECT_EQ(image::hamming(kB, kS1), 12);
  EXPECT_EQ(image::hamming(kB, kS2), 4);
}

TEST(SessionComparison, ParsesViews) {
  auto v = scan::parse_view_spec("Pancreas  Transverse");
  EXPECT_EQ(v.kind, scan::ViewSpec::Kind::kAnnotation);
  EXPECT_EQ(v.organ, "pancreas");
  EXPECT_EQ(v.plane, "transverse");
  v = scan::parse_view_spec("right_kidney sagittal");
  EXPECT_EQ(v.organ, "right kidney");
  v = scan::parse_view_spec("t=12.5");
  EXPECT_EQ(v.kind, scan::ViewSpec::Kind::kTime);
  EXPECT_DOUBLE_EQ(v.t_s, 12.5);
  v = scan::parse_view_spec("frame=120");
  EXPECT_EQ(v.kind, scan::ViewSpec::Kind::kFrame);
  EXPECT_EQ(v.frame, 120u);
  for (const char* bad : {"pancreas", "t=", "t=abc", "t=1s", "frame=-1", "frame=1.5", "index=3", ""})
    EXPECT_THROW(scan::parse_view_spec(bad), UsageError) << bad;
}

TEST(SessionComparison, FindsThePlantedPairsAndThePapersReductions) {
  const io::Session f = freehand_session(), r = robot_session();
  ASSERT_EQ(io::validate(f), "");
  ASSERT_EQ(io::validate(r), "");
  scan::SessionComparisonOptions o;
  const auto c = scan::compare_sessions(f, "freehand.h5", r, "robot.h5", specs({"pancreas transverse", "liver sagittal"}), o);
  ASSERT_EQ(c.views.size(), 2u);
  EXPECT_EQ(c.second_frames, 40u);
  EXPECT_EQ(c.second_candidates, 38u);  // frame 8 out of contact, frame 9 without a pose
  EXPECT_EQ(c.first_candidates, 40u);

  for (const Planted* pl : {&kPancreas, &kLiver}) {
    const auto& v = c.views[pl == &kPancreas ? 0 : 1];
    EXPECT_EQ(v.first.frame, pl->freehand);
    EXPECT_EQ(v.second.frame, pl->robot);
    const double tf = 0.1 * static_cast<double>(pl->freehand);
    const Eigen::Vector3d pf(0.02 * tf, 0.0, 0.0);
    const Eigen::Quaterniond qf = plane_orientation(tf);
    const Eigen::Vector3d expected_f = image_centre(pf, qf, calibration());
    const Eigen::Vector3d expected_r = image_centre(pf + pl->offset, qf * pl->turn, calibration());
    EXPECT_NEAR((v.first.position - expected_f).norm(), 0.0, 1e-12);
    EXPECT_NEAR((v.second.position - expected_r).norm(), 0.0, 1e-12);
    EXPECT_NEAR(v.distance.position_m, (expected_r - expected_f).norm(), 1e-12);
    EXPECT_NEAR(v.distance.position_m, pl->offset.norm(), 0.02e-3);  // the turn moves the centre a little
    const double angle = pl == &kPancreas ? 1.0 : 0.5;
    EXPECT_NEAR(v.distance.angle_rad / kDeg, angle, 1e-9);
    EXPECT_NEAR(v.distance.metric_m, std::hypot(v.distance.position_m, 0.05 * angle * kDeg), 1e-12);
  }
  EXPECT_EQ(c.views[0].organ, "pancreas");
  EXPECT_EQ(c.views[1].organ, "liver");
  EXPECT_EQ(c.views[0].first_candidates, 20u);  // pancreas frames 0..19 (t <= 1.95 s)

  EXPECT_EQ(c.image_ids, (std::vector<std::string>{"F1", "F2", "S1", "S2"}));
  EXPECT_EQ(c.hashes, (std::vector<image::Hash64>{kA, kB, kS1, kS2}));
  const std::vector<int> hamming = {0, 11, 3, 11,   //
                                    11, 0, 12, 4,   //
                                    3, 12, 0, 14,   //
                                    11, 4, 14, 0};
  EXPECT_EQ(c.hamming, hamming);
  EXPECT_EQ(c.normalization_bits, 11);
  for (std::size_t k = 0; k < 16; ++k) EXPECT_DOUBLE_EQ(c.normalized[k], hamming[k] / 11.0) << k;
  EXPECT_DOUBLE_EQ(c.normalized_at(0, 1), 1.0);
  EXPECT_DOUBLE_EQ(c.normalized_at(0, 0), 0.0);

  ASSERT_EQ(c.reductions.size(), 2u);
  EXPECT_EQ(c.reductions[0].matching, 2u);
  EXPECT_EQ(c.reductions[0].opposite, 3u);
  EXPECT_NEAR(*c.reductions[0].reduction_pct, 800.0 / 11.0, 1e-9);  // 72.7 %
  EXPECT_NEAR(*c.reductions[1].reduction_pct, 200.0 / 3.0, 1e-9);   // 66.7 %
  EXPECT_DOUBLE_EQ(*c.reductions[0].paper_pct, 72.7);
  EXPECT_DOUBLE_EQ(*c.reductions[1].paper_pct, 66.7);
  EXPECT_TRUE(c.reductions[0].matching_closer());
  EXPECT_TRUE(c.reductions[1].matching_closer());
}

TEST(SessionComparison, ResultMatchesItsSchema) {
  const io::Session f = freehand_session(), r = robot_session();
  scan::SessionComparisonOptions o;
  const auto c = scan::compare_sessions(f, "freehand.h5", r, "robot.h5", specs({"pancreas transverse", "liver sagittal"}), o);
  nlohmann::json j = {{"inputs", {{"first", "freehand.h5"}, {"second", "robot.h5"}}}};
  j.update(c.to_json(o));
  j["provenance"] = provenance().to_json();
  const auto errors = io::schema_errors(j, "compare-sessions");
  EXPECT_TRUE(errors.empty()) << errors.front();
  EXPECT_EQ(j["images"][2]["dhash"], image::to_hex(kS1));
  EXPECT_EQ(j["views"][0]["second"]["frame"], 7);
  EXPECT_NEAR(j["views"][0]["pose_distance"]["angle_deg"].get<double>(), 1.0, 1e-9);
  EXPECT_EQ(j["normalization"]["bits"], 11);
  EXPECT_EQ(j["reductions"][1]["opposite"]["image"], "S1");
  // The schema can fail.
  auto broken = j;
  broken["reductions"][0].erase("reduction_pct");
  EXPECT_FALSE(io::schema_errors(broken, "compare-sessions").empty());
  broken = j;
  broken["images"][0]["dhash"] = "xyz";
  EXPECT_FALSE(io::schema_errors(broken, "compare-sessions").empty());
}

TEST(SessionComparison, TimeAndFrameViews) {
  const io::Session f = freehand_session(), r = robot_session();
  const auto c = scan::compare_sessions(f, "f.h5", r, "r.h5", specs({"frame=12", "t=2.62"}), {});
  EXPECT_EQ(c.views[0].first.frame, 12u);
  EXPECT_EQ(c.views[0].second.frame, 7u);
  EXPECT_EQ(c.views[1].first.frame, 26u);  // t = 2.6 s is the nearest frame
  EXPECT_EQ(c.views[1].second.frame, 30u);
  EXPECT_FALSE(c.reductions[0].paper_pct.has_value());
  EXPECT_NEAR(*c.reductions[0].reduction_pct, 800.0 / 11.0, 1e-9);
}

TEST(SessionComparison, OrganByPrefixAndAmbiguity) {
  const io::Session f = freehand_session(), r = robot_session();
  const auto c = scan::compare_sessions(f, "f.h5", r, "r.h5", specs({"panc transverse", "Liver Sagittal"}), {});
  EXPECT_EQ(c.views[0].organ, "pancreas");
  EXPECT_EQ(c.views[1].second.frame, 30u);
  const std::string e = input_error(
      [&] { scan::compare_sessions(f, "f.h5", r, "r.h5", specs({"kidney sagittal", "liver sagittal"}), {}); });
  EXPECT_NE(e.find("f.h5: "), std::string::npos) << e;
  EXPECT_NE(e.find("ambiguous"), std::string::npos) << e;
  EXPECT_NE(e.find("right_kidney"), std::string::npos) << e;
}

TEST(SessionComparison, TiesGoToTheLowestFrames) {
  // The robot session is the freehand session itself: every frame matches itself at d = 0, the
  // lowest FIRST frame of the annotation wins, and its own frame index on the SECOND side.
  const io::Session f = freehand_session();
  const auto c = scan::compare_sessions(f, "f.h5", f, "f.h5", specs({"pancreas transverse", "liver sagittal"}), {});
  EXPECT_EQ(c.views[0].first.frame, 0u);
  EXPECT_EQ(c.views[0].second.frame, 0u);
  EXPECT_EQ(c.views[1].first.frame, 20u);
  EXPECT_EQ(c.views[1].second.frame, 20u);
  EXPECT_DOUBLE_EQ(c.views[1].distance.metric_m, 0.0);
  EXPECT_EQ(c.reductions[0].matching_bits, 0);
  EXPECT_DOUBLE_EQ(*c.reductions[0].reduction_pct, 100.0);
}

TEST(SessionComparison, DifferentCalibrationsCompareImagePlanes) {
  // The same probe track, the second session's image 6 mm further along probe x. In the
  // pancreas pass probe x is phantom x, the direction of travel: the image of frame 5 (x = 10 mm)
  // is the image of the second session's frame 2 (4 mm + 6 mm). In the liver pass probe x is
  // phantom y, across the track: frame 30 stays the nearest, 6 mm away.
  const io::Session f = freehand_session();
  io::Session g = f;
  g.ultrasound->image_to_probe = calibration(0.006);
  const auto c = scan::compare_sessions(f, "f.h5", g, "g.h5", specs({"frame=5", "frame=30"}), {});
  EXPECT_EQ(c.views[0].second.frame, 2u);
  EXPECT_NEAR(c.views[0].distance.position_m, 0.0, 1e-9);
  EXPECT_NEAR(c.views[0].distance.angle_rad, 0.0, 1e-9);
  EXPECT_EQ(c.views[1].second.frame, 30u);
  EXPECT_NEAR(c.views[1].distance.position_m, 0.006, 1e-9);
}

TEST(SessionComparison, MoreThanTwoViewsUseTheNearestWrongImage) {
  const io::Session f = freehand_session(), r = robot_session();
  const auto c = scan::compare_sessions(f, "f.h5", r, "r.h5", specs({"frame=12", "frame=26", "frame=3"}), {});
  ASSERT_EQ(c.size(), 6u);
  for (std::size_t i = 0; i < 3; ++i) {
    int nearest = 65;
    std::size_t which = 0;
    for (std::size_t j = 0; j < 3; ++j)
      if (j != i && c.hamming_at(i, 3 + j) < nearest) {
        nearest = c.hamming_at(i, 3 + j);
        which = 3 + j;
      }
    EXPECT_EQ(c.reductions[i].opposite, which);
    EXPECT_EQ(c.reductions[i].opposite_bits, nearest);
  }
}

TEST(SessionComparison, RefusesBadInput) {
  const io::Session f = freehand_session(), r = robot_session();
  std::string e = input_error([&] { scan::compare_sessions(f, "f.h5", r, "r.h5", specs({"spleen sagittal", "liver sagittal"}), {}); });
  EXPECT_NE(e.find("f.h5: no annotation with organ 'spleen' and plane 'sagittal'"), std::string::npos) << e;
  EXPECT_NE(e.find("'pancreas transverse'"), std::string::npos) << e;
  EXPECT_NE(e.find("'liver sagittal'"), std::string::npos) << e;
  e = input_error([&] { scan::compare_sessions(f, "f.h5", r, "r.h5", specs({"frame=99", "frame=1"}), {}); });
  EXPECT_NE(e.find("f.h5: --at 'frame=99': frame 99 requested, the session has 40 frames"), std::string::npos) << e;
  e = input_error([&] { scan::compare_sessions(f, "f.h5", r, "r.h5", specs({"t=100", "frame=1"}), {}); });
  EXPECT_NE(e.find("outside the frames' times"), std::string::npos) << e;
  // The same FIRST frame twice: a normalisation distance of 0 bits.
  e = input_error([&] { scan::compare_sessions(f, "f.h5", r, "r.h5", specs({"frame=12", "t=1.2"}), {}); });
  EXPECT_NE(e.find("f.h5: images F1 (f.h5 frame 12) and F2 (f.h5 frame 12) have the same dHash"), std::string::npos) << e;
  EXPECT_THROW(scan::compare_sessions(f, "f.h5", r, "r.h5", specs({"frame=12"}), {}), UsageError);
  io::Session no_images = r;
  no_images.ultrasound.reset();
  e = input_error([&] { scan::compare_sessions(f, "f.h5", no_images, "r.h5", specs({"frame=12", "frame=26"}), {}); });
  EXPECT_NE(e.find("r.h5: /streams/ultrasound: missing"), std::string::npos) << e;
  io::Session no_pose = f;
  no_pose.probe_pose.reset();
  e = input_error([&] { scan::compare_sessions(no_pose, "f.h5", r, "r.h5", specs({"frame=12", "frame=26"}), {}); });
  EXPECT_NE(e.find("f.h5: /streams/probe_pose: missing"), std::string::npos) << e;
  io::Session lifted = r;
  for (auto& F : lifted.wrench->force) F.setZero();
  e = input_error([&] { scan::compare_sessions(f, "f.h5", lifted, "r.h5", specs({"frame=12", "frame=26"}), {}); });
  EXPECT_NE(e.find("r.h5: no frame with a valid pose and the probe in contact"), std::string::npos) << e;
}

TEST(SessionComparison, ReadsFramesFromTheFileWithoutPixels) {
  const auto dir = test::scratch_dir("session_comparison");
  const std::string fp = (dir / "freehand.h5").string(), rp = (dir / "robot.h5").string();
  io::write_session(fp, freehand_session(), true);
  io::write_session(rp, robot_session(), true);
  io::SessionRequirements req;
  req.ultrasound = req.probe_pose = req.skip_pixels = true;
  const io::Session f = io::read_session(fp, req), r = io::read_session(rp, req);
  ASSERT_TRUE(f.ultrasound->pixels.empty());
  const auto c = scan::compare_sessions(f, fp, r, rp, specs({"pancreas transverse", "liver sagittal"}), {});
  EXPECT_EQ(c.hashes, (std::vector<image::Hash64>{kA, kB, kS1, kS2}));
  const cv::Mat fig = scan::render_comparison(c, "freehand.h5", "robot.h5");
  EXPECT_EQ(fig.type(), CV_8UC3);
  EXPECT_GT(fig.cols, 900);
  EXPECT_GT(fig.rows, 600);
}
