// The B-mode simulator: rib shadows, acoustic contact, lesion and cyst contrast,
// reproducibility, and the exactness of the image calibration (image_to_probe).
//
// With ROBUS_BMODE_DOCS_DIR set, BMode.WritesDocumentationFrames writes the PNG frames shown in
// docs/bmode.md into that directory.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "sim/bmode.h"
#include "sim/phantom.h"

using robus::sim::BModeSimulator;
using robus::sim::Phantom;
using robus::sim::ProbeGeometry;
using robus::sim::Tissue;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A probe pose with the face centre `press` below the skin point above (x, z), the normal
// along `normal` (default: the skin normal) and the image's lateral axis as close as possible
// to `lateral`.
Eigen::Isometry3d make_pose(const Eigen::Vector3d& centre, const Eigen::Vector3d& normal,
                            const Eigen::Vector3d& lateral) {
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d t = (lateral - lateral.dot(n) * n).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = t;
  T.linear().col(1) = n.cross(t);
  T.linear().col(2) = n;
  T.translation() = centre;
  return T;
}

Eigen::Isometry3d skin_pose(const Phantom& ph, double x, double z, const Eigen::Vector3d& lateral,
                            double press = 0.003) {
  const Eigen::Vector3d n = ph.skin_normal(x, z);
  return make_pose(ph.skin_point(x, z) - press * n, n, lateral);
}

// Direction of the ribs (parallel to the costal margin) at lateral position x, in (x, 0, z).
Eigen::Vector3d rib_direction(const Phantom& ph, double x) {
  const double h = 1e-4;
  const double slope = (ph.rib_margin_z(x + h) - ph.rib_margin_z(x - h)) / (2 * h);
  return Eigen::Vector3d(1.0, 0.0, slope).normalized();
}

// Over a rib near (x, z): the centre of the rib crossed by the perpendicular to the ribs
// through (x, z) that is nearest to it, found by probing the phantom 20 mm under the skin.
Eigen::Vector2d nearest_rib_centre(const Phantom& ph, double x, double z) {
  const Eigen::Vector3d r = rib_direction(ph, x);
  const Eigen::Vector2d perp(-r.z(), r.x());
  const double depth = ph.options().skin_to_bone + ph.options().rib_radius;
  double best = 1e9, best_s = 0.0, run_start = 0.0;
  bool in = false;
  for (double s = -0.03; s <= 0.03; s += 0.0002) {
    const double xs = x + s * perp.x(), zs = z + s * perp.y();
    const Eigen::Vector3d q = ph.skin_point(xs, zs) - depth * ph.skin_normal(xs, zs);
    const bool bone = ph.tissue_at(q) == Tissue::kRib;
    if (bone && !in) run_start = s;
    if (!bone && in) {
      const double c = 0.5 * (run_start + s);
      if (std::abs(c) < std::abs(best)) best = c, best_s = c;
    }
    in = bone;
  }
  return {x + best_s * perp.x(), z + best_s * perp.y()};
}

// A pose whose central beam passes through `target`, imaging in a plane parallel to the ribs
// (through an intercostal space where the target lies under the rib cage): of the candidate
// face centres on the skin around the target's projection, the one with the least tilt from
// the skin normal whose beams around the target meet no bone.
Eigen::Isometry3d pose_through(const Phantom& ph, const Eigen::Vector3d& target, double press = 0.004) {
  const Eigen::Vector3d r = rib_direction(ph, target.x());
  double best_tilt = 1e9;
  Eigen::Isometry3d best = Eigen::Isometry3d::Identity();
  for (double sx = -0.04; sx <= 0.0401; sx += 0.002)
    for (double sz = -0.04; sz <= 0.0401; sz += 0.002) {
      const double xs = target.x() + sx, zs = target.z() + sz;
      if (!ph.in_footprint(xs, zs)) continue;
      const Eigen::Vector3d ns = ph.skin_normal(xs, zs);
      const Eigen::Vector3d c = ph.skin_point(xs, zs) - press * ns;
      const Eigen::Vector3d n = (c - target).normalized();
      const double tilt = std::acos(std::clamp(n.dot(ns), -1.0, 1.0));
      if (tilt > 35.0 * kPi / 180.0 || tilt >= best_tilt) continue;
      const Eigen::Isometry3d T = make_pose(c, n, r);
      bool bone = false;
      for (double u = -0.012; u <= 0.0121 && !bone; u += 0.004) {
        const Eigen::Vector3d a = T * Eigen::Vector3d(u, 0, 0), b = target + u * T.linear().col(0);
        for (int k = 0; k <= 150 && !bone; ++k) bone = ph.is_bone(a + (b - a) * (k / 150.0));
      }
      if (bone) continue;
      best_tilt = tilt;
      best = T;
    }
  EXPECT_LT(best_tilt, 1.0) << "no rib-free window onto the target";
  return best;
}

// Pixel (col, row) where the phantom-frame point p projects.
Eigen::Vector2d project(const BModeSimulator& sim, const Eigen::Isometry3d& pose, const Eigen::Vector3d& p) {
  const Eigen::Vector4d q = sim.image_to_probe().inverse() * (pose.inverse() * p).homogeneous();
  return {q.x() / sim.spacing_x_m(), q.y() / sim.spacing_y_m()};
}

// Mean over fan pixels whose distance from `c` (px) is in [r0, r1).
double disc_mean(const cv::Mat& img, const cv::Mat& mask, const Eigen::Vector2d& c, double r0, double r1) {
  double sum = 0.0;
  long n = 0;
  for (int row = 0; row < img.rows; ++row)
    for (int col = 0; col < img.cols; ++col) {
      const double d = std::hypot(col - c.x(), row - c.y());
      if (d < r0 || d >= r1 || !mask.at<std::uint8_t>(row, col)) continue;
      sum += img.at<std::uint8_t>(row, col);
      ++n;
    }
  return n ? sum / n : 0.0;
}

// Mean over fan pixels deeper than `depth` below the face centre.
double deep_mean(const BModeSimulator& sim, const cv::Mat& img, double depth) {
  const double z_top = sim.image_to_probe()(2, 3);
  const int row0 = static_cast<int>(std::ceil((z_top + depth) / sim.spacing_y_m()));
  double sum = 0.0;
  long n = 0;
  for (int row = row0; row < img.rows; ++row)
    for (int col = 0; col < img.cols; ++col)
      if (sim.fan_mask().at<std::uint8_t>(row, col)) sum += img.at<std::uint8_t>(row, col), ++n;
  return n ? sum / n : 0.0;
}

const robus::sim::Lesion& lesion(const Phantom& ph, const std::string& name) {
  for (const auto& l : ph.lesions())
    if (l.name == name) return l;
  throw std::runtime_error("no lesion " + name);
}

const Eigen::Vector3d kX(1, 0, 0), kZ(0, 0, 1);

}  // namespace

TEST(BMode, RibShadowIsDarkBelowTheRibs) {
  const Phantom ph;
  BModeSimulator sim(ph);
  cv::Mat soft, rib_along, rib_across;
  const Eigen::Isometry3d soft_pose = skin_pose(ph, 0.03, -0.05, kX);
  const Eigen::Vector2d rc = nearest_rib_centre(ph, 0.07, 0.08);
  const Eigen::Isometry3d along = skin_pose(ph, rc.x(), rc.y(), rib_direction(ph, rc.x()));
  const Eigen::Isometry3d across = skin_pose(ph, 0.07, 0.08, kX);
  sim.render(soft_pose, 0, soft);
  sim.render(along, 0, rib_along);
  sim.render(across, 0, rib_across);
  const double m_soft = deep_mean(sim, soft, 0.035), m_along = deep_mean(sim, rib_along, 0.035);
  const double m_across = deep_mean(sim, rib_across, 0.035);
  std::printf("[ BMode    ] rib centre (%.4f, %.4f); deep (>35 mm) mean: soft %.1f, along a rib %.1f "
              "(ratio %.3f), transverse over the ribs %.1f (ratio %.3f); contact soft %.2f rib %.2f\n",
              rc.x(), rc.y(), m_soft, m_along, m_along / m_soft, m_across, m_across / m_soft,
              sim.contact_fraction(soft_pose), sim.contact_fraction(along));
  EXPECT_GT(m_soft, 15.0);
  EXPECT_LT(m_along, 0.3 * m_soft);
  // A transverse plane over the ribs crosses ribs and intercostal gaps (with the brighter,
  // less attenuating liver below the gaps): shadowed columns are dark, the gaps are not.
  EXPECT_GT(m_across, m_along);
}

TEST(BMode, ContactLiftedAndTilted) {
  const Phantom ph;
  BModeSimulator sim(ph);
  const Eigen::Isometry3d pressed = skin_pose(ph, 0.03, -0.05, kX, 0.003);
  const Eigen::Isometry3d lifted = skin_pose(ph, 0.03, -0.05, kX, -0.005);
  cv::Mat img;
  sim.render(lifted, 0, img);
  double mn, mx;
  cv::minMaxLoc(img, &mn, &mx);
  std::printf("[ BMode    ] contact pressed 3 mm %.3f, lifted 5 mm %.3f (max %.0f)\n",
              sim.contact_fraction(pressed), sim.contact_fraction(lifted), mx);
  EXPECT_GT(sim.contact_fraction(pressed), 0.6);
  EXPECT_EQ(sim.contact_fraction(lifted), 0.0);
  EXPECT_LT(mx, 5.0);

  // Tilt in the image plane about the face centre: the +x_p half of the face lifts off.
  const Eigen::Isometry3d tilted = pressed * Eigen::AngleAxisd(-20.0 * kPi / 180.0, Eigen::Vector3d::UnitY());
  const double cf = sim.contact_fraction(tilted);
  sim.render(tilted, 0, img);
  const cv::Mat& mask = sim.fan_mask();
  const int W = img.cols;
  const cv::Rect left(0, 0, W / 3, img.rows), right(W - W / 3, 0, W / 3, img.rows);
  const double m_left = cv::mean(img(left), mask(left))[0], m_right = cv::mean(img(right), mask(right))[0];
  std::printf("[ BMode    ] tilted 20 deg: contact %.3f, mean left third %.1f, right third %.1f\n", cf,
              m_left, m_right);
  EXPECT_GT(cf, 0.2);
  EXPECT_LT(cf, 0.8);
  EXPECT_LT(m_right, 1.0);
  EXPECT_GT(m_left, 20.0);
}

// Lesion and cyst contrast in images through their centres. The echogenic metastasis is
// 4.5 dB above the liver (echogenicity 0.92 vs 0.55); with log compression the gray-level
// ratio is 1 + contrast / (liver level above black), so the lesion test uses a liver-lesion
// display preset (narrow 30 dB dynamic range, as a sonographer would choose to make focal
// lesions conspicuous); the default preset's ratio is reported as well.
TEST(BMode, EchogenicLesionBrighterAndCystDarker) {
  const Phantom ph;
  robus::sim::BModeParameters lesion_preset;
  lesion_preset.dynamic_range_db = 30.0;
  lesion_preset.gain_db = -19.0;
  lesion_preset.noise_db = -19.0;
  BModeSimulator sim(ph, {}, 1, lesion_preset), sim_default(ph);
  cv::Mat img;
  const auto& met = lesion(ph, "hepatic_metastasis");
  const Eigen::Isometry3d pose = pose_through(ph, met.center);
  const Eigen::Vector2d c = project(sim, pose, met.center);
  const double r = 0.5 * met.diameter / sim.spacing_x_m();
  sim_default.render(pose, 0, img);
  const double d_in = disc_mean(img, sim.fan_mask(), c, 0.0, 0.7 * r);
  const double d_ring = disc_mean(img, sim.fan_mask(), c, 1.3 * r, 1.8 * r);
  sim.render(pose, 0, img);
  const double inside = disc_mean(img, sim.fan_mask(), c, 0.0, 0.7 * r);
  const double ring = disc_mean(img, sim.fan_mask(), c, 1.3 * r, 1.8 * r);
  std::printf("[ BMode    ] echogenic lesion at px (%.1f, %.1f) r %.1f px: lesion preset inside %.1f ring %.1f "
              "ratio %.3f; default preset inside %.1f ring %.1f ratio %.3f\n",
              c.x(), c.y(), r, inside, ring, inside / ring, d_in, d_ring, d_in / d_ring);
  EXPECT_GT(inside, 1.3 * ring);
  EXPECT_GT(d_in, 1.15 * d_ring);

  // The hepatic cyst lies under the lateral rib cage with no rib-free window within 35 deg of
  // the skin normal; the renal cyst (left kidney) is reachable.
  const auto& cyst = lesion(ph, "renal_cyst");
  const Eigen::Isometry3d cpose = pose_through(ph, cyst.center);
  sim_default.render(cpose, 0, img);
  const Eigen::Vector2d cc = project(sim_default, cpose, cyst.center);
  const double cr = 0.5 * cyst.diameter / sim_default.spacing_x_m();
  const double cin = disc_mean(img, sim_default.fan_mask(), cc, 0.0, 0.7 * cr);
  const double cring = disc_mean(img, sim_default.fan_mask(), cc, 1.3 * cr, 1.8 * cr);
  std::printf("[ BMode    ] renal cyst at px (%.1f, %.1f) r %.1f px: inside %.1f ring %.1f ratio %.3f\n",
              cc.x(), cc.y(), cr, cin, cring, cin / cring);
  EXPECT_GT(cring, 15.0);
  EXPECT_LT(cin, 0.2 * cring);
}

TEST(BMode, ReproducibleForSeedAndFrame) {
  const Phantom ph;
  BModeSimulator a(ph, {}, 7), b(ph, {}, 7), c(ph, {}, 8);
  const Eigen::Isometry3d pose = skin_pose(ph, 0.03, -0.05, kX);
  cv::Mat ia, ib, ic, ia2, ia_next;
  a.render(pose, 3, ia);
  b.render(pose, 3, ib);
  c.render(pose, 3, ic);
  a.render(pose, 3, ia2);
  a.render(pose, 4, ia_next);
  EXPECT_EQ(cv::norm(ia, ib, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(ia, ia2, cv::NORM_INF), 0.0);
  const double diff_seed = cv::norm(ia, ic, cv::NORM_L1) / cv::countNonZero(a.fan_mask());
  const double diff_frame = cv::norm(ia, ia_next, cv::NORM_L1) / cv::countNonZero(a.fan_mask());
  std::printf("[ BMode    ] mean |diff| per fan pixel: other seed %.2f, next frame %.2f\n", diff_seed, diff_frame);
  EXPECT_GT(diff_seed, 5.0);
  EXPECT_GT(diff_frame, 0.0);
  EXPECT_LT(diff_frame, diff_seed);
  // The output buffer is reused.
  const std::uint8_t* data = ia.data;
  a.render(pose, 5, ia);
  EXPECT_EQ(ia.data, data);
}

TEST(BMode, ImageToProbeLocatesPointTargets) {
  const Phantom ph;
  BModeSimulator sim(ph);
  const ProbeGeometry& g = sim.geometry();
  // The calibration is rigid and right-handed, with the documented axes.
  const Eigen::Matrix4d M = sim.image_to_probe();
  const Eigen::Matrix3d Rm = M.topLeftCorner(3, 3);
  EXPECT_NEAR((Rm * Rm.transpose() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(Rm.determinant(), 1.0, 1e-12);
  EXPECT_NEAR(M(0, 0), 1.0, 1e-12);
  EXPECT_NEAR(M(2, 1), -1.0, 1e-12);
  EXPECT_NEAR(M(1, 2), 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(sim.spacing_x_m(), sim.spacing_y_m());
  // The fan fits the image: both outer elements and the tip of the centre beam are inside.
  const double half = 0.5 * g.fov_rad;
  for (const Eigen::Vector3d& q : {Eigen::Vector3d(g.radius_m * std::sin(half), 0, g.radius_m * (1 - std::cos(half))),
                                   Eigen::Vector3d(-g.radius_m * std::sin(half), 0, g.radius_m * (1 - std::cos(half))),
                                   Eigen::Vector3d(0, 0, -g.depth_m)}) {
    const Eigen::Vector4d px = M.inverse() * q.homogeneous();
    EXPECT_GE(px.x() / sim.spacing_x_m(), -0.5);
    EXPECT_LE(px.x() / sim.spacing_x_m(), g.width_px - 0.5);
    EXPECT_GE(px.y() / sim.spacing_y_m(), -0.5);
    EXPECT_LE(px.y() / sim.spacing_y_m(), g.height_px - 0.5);
  }

  // Point targets at known phantom-frame positions appear where image_to_probe predicts.
  const Eigen::Isometry3d pose = skin_pose(ph, -0.06, -0.10, kZ, 0.006) *
                                 Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ());  // off-axis yaw
  const Eigen::Vector3d in_probe[] = {{0.0, 0.0, -0.03}, {0.025, 0.0, -0.07}, {-0.04, 0.0, -0.10},
                                      {0.045, 0.0, -0.095}, {-0.02, 0.0, -0.06}};
  // Each target is located in the difference from the same frame without it (everything
  // else is byte-identical), as the intensity-weighted centroid of its blob.
  double worst = 0.0;
  cv::Mat img, bg, diff;
  sim.set_point_targets({});
  sim.render(pose, 0, bg);
  for (const auto& q : in_probe) {
    const Eigen::Vector3d world = pose * q;
    sim.set_point_targets({world}, 300.0);
    sim.render(pose, 0, img);
    cv::subtract(img, bg, diff);
    const Eigen::Vector2d pred = project(sim, pose, world);
    double mx;
    cv::Point at;
    cv::minMaxLoc(diff, nullptr, &mx, nullptr, &at);
    double sx = 0, sy = 0, sw = 0;
    for (int row = std::max(0, at.y - 12); row <= std::min(diff.rows - 1, at.y + 12); ++row)
      for (int col = std::max(0, at.x - 12); col <= std::min(diff.cols - 1, at.x + 12); ++col) {
        const double v = diff.at<std::uint8_t>(row, col);
        if (v < 0.25 * mx) continue;
        sx += v * col, sy += v * row, sw += v;
      }
    const Eigen::Vector2d found(sx / sw, sy / sw);
    const double err = (found - pred).norm();
    worst = std::max(worst, err);
    std::printf("[ BMode    ] target probe (%.3f, %.3f): predicted px (%.2f, %.2f) found (%.2f, %.2f) err %.2f px\n",
                q.x(), q.z(), pred.x(), pred.y(), found.x(), found.y(), err);
    EXPECT_GT(mx, 50.0);
    EXPECT_LT(err, 0.75);
  }
  std::printf("[ BMode    ] worst point-target error %.2f px (%.2f mm)\n", worst, worst * sim.spacing_x_m() * 1e3);
}

TEST(BMode, WritesDocumentationFrames) {
  const char* dir = std::getenv("ROBUS_BMODE_DOCS_DIR");
  if (!dir) GTEST_SKIP() << "set ROBUS_BMODE_DOCS_DIR to write the docs/bmode-*.png frames";
  const Phantom ph;
  BModeSimulator sim(ph);
  cv::Mat img;
  const std::string d(dir);
  struct Frame {
    const char* name;
    Eigen::Isometry3d pose;
  } frames[] = {
      {"bmode-soft-tissue.png", skin_pose(ph, 0.03, -0.05, kX, 0.006)},
      {"bmode-rib-shadow.png", skin_pose(ph, 0.07, 0.08, kX, 0.006)},
      {"bmode-no-contact.png", skin_pose(ph, 0.03, -0.05, kX, -0.005)},
      {"bmode-lesion.png", pose_through(ph, lesion(ph, "hepatic_metastasis").center, 0.006)},
  };
  // The lesion frame with the liver-lesion preset of the lesion test (narrow dynamic range).
  robus::sim::BModeParameters lesion_preset;
  lesion_preset.dynamic_range_db = 30.0;
  lesion_preset.gain_db = -19.0;
  lesion_preset.noise_db = -19.0;
  BModeSimulator sim_lesion(ph, {}, 1, lesion_preset);
  for (const auto& f : frames) {
    BModeSimulator& s = std::string(f.name) == "bmode-lesion.png" ? sim_lesion : sim;
    s.render(f.pose, 0, img);
    ASSERT_TRUE(cv::imwrite(d + "/" + f.name, img));
    std::printf("[ BMode    ] wrote %s/%s (contact %.2f)\n", dir, f.name, sim.contact_fraction(f.pose));
  }
}
