// The simulated stereo camera: size and content of the cloud, its noise against the true skin,
// holes at grazing angles, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iostream>

#include "core/errors.h"
#include "sim/phantom.h"
#include "sim/stereo_camera.h"

using namespace robus;
using sim::SurfaceLabel;

namespace {

constexpr double kPi = 3.14159265358979323846;

const sim::Phantom& phantom() {
  static const sim::Phantom p;
  return p;
}

struct Render {
  io::PointCloud cloud;
  sim::StereoRenderInfo info;
};

const Render& default_render() {
  static const Render r = [] {
    Render x;
    x.cloud = sim::render_cloud(phantom(), {}, &x.info);
    return x;
  }();
  return r;
}

std::size_t count(const sim::StereoRenderInfo& info, SurfaceLabel l) {
  return info.label_counts[static_cast<int>(l)];
}

// Within `tol` of the true phantom surface (the top skin, or one of the end faces).
bool near_phantom_surface(const Eigen::Vector3d& p, double tol) {
  const auto& ph = phantom();
  const double L = ph.options().half_length;
  const double s = ph.skin_height(p.x(), std::clamp(p.z(), -L, L));
  if (std::abs(p.z()) <= L + tol && s > 0.0 && std::abs(ph.depth_below_skin(Eigen::Vector3d(p.x(), p.y(), std::clamp(p.z(), -L, L)))) < tol)
    return true;
  // End faces: |z| = L, 0 <= y <= S(x, +-L).
  const double zf = p.z() > 0 ? L : -L;
  const double sf = ph.skin_height(p.x(), zf);
  return std::abs(std::abs(p.z()) - L) < tol && sf > 0.0 && p.y() > -tol && p.y() < sf + tol;
}

}  // namespace

TEST(StereoCamera, DefaultCloudSizeViewpointAndContent) {
  const auto& [cloud, info] = default_render();
  const sim::StereoCameraOptions o;
  std::cout << "[ stereo   ] " << cloud.size() << " points of " << info.pixels << " pixels in " << info.seconds
            << " s; misses " << info.misses << ", grazing holes " << info.dropped_grazing << ", random holes "
            << info.dropped_random << ", flying pixels " << info.flying_pixels << ", outliers " << info.outliers << "\n";
  for (int i = 0; i < static_cast<int>(SurfaceLabel::kCount); ++i)
    std::cout << "[ stereo   ]   " << sim::surface_label_name(static_cast<SurfaceLabel>(i)) << " "
              << info.label_counts[i] << "\n";
  EXPECT_GE(cloud.size(), 250000u);
  EXPECT_LE(cloud.size(), 320000u);
  EXPECT_EQ(info.pixels, 640u * 480u);
  ASSERT_EQ(cloud.colors.size(), cloud.size());
  EXPECT_TRUE(cloud.normals.empty());
  ASSERT_EQ(info.labels.size(), cloud.size());
  for (const auto& p : cloud.points) ASSERT_TRUE(p.allFinite());
  // The viewpoint is the camera's optical frame in the phantom frame: +z looks at look_at.
  ASSERT_TRUE(cloud.has_viewpoint);
  EXPECT_LT((cloud.viewpoint_position - o.position).norm(), 1e-12);
  const Eigen::Vector3d fwd = cloud.viewpoint_orientation * Eigen::Vector3d::UnitZ();
  EXPECT_LT((fwd - (o.look_at - o.position).normalized()).norm(), 1e-9);
  const Eigen::Vector3d down = cloud.viewpoint_orientation * Eigen::Vector3d::UnitY();
  EXPECT_LT(down.dot(o.up), 0.0);  // image y (down) points away from the up vector
  // Points are in the phantom frame: the table top is at y = 0.
  std::size_t table_top = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (info.labels[i] == SurfaceLabel::kTable && std::abs(cloud.points[i].y()) < 0.005) ++table_top;
  EXPECT_GT(table_top, count(info, SurfaceLabel::kTable) * 9 / 10);
  for (SurfaceLabel l : {SurfaceLabel::kPhantomSkin, SurfaceLabel::kPhantomEndFace, SurfaceLabel::kTable,
                         SurfaceLabel::kBox, SurfaceLabel::kBottle, SurfaceLabel::kTowel, SurfaceLabel::kFlyingPixel})
    EXPECT_GT(count(info, l), 0u) << sim::surface_label_name(l);
  EXPECT_GT(info.flying_pixels, 50u);
  EXPECT_LT(info.flying_pixels + info.outliers, cloud.size() / 100);
}

TEST(StereoCamera, PhantomFractionAgainstTheTrueSkin) {
  const auto& [cloud, info] = default_render();
  std::size_t near = 0, labelled = 0, labelled_near = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const bool n = near_phantom_surface(cloud.points[i].cast<double>(), 0.002);
    near += n ? 1 : 0;
    if (info.labels[i] == SurfaceLabel::kPhantomSkin || info.labels[i] == SurfaceLabel::kPhantomEndFace) {
      ++labelled;
      labelled_near += n ? 1 : 0;
    }
  }
  const double frac = double(near) / cloud.size();
  std::cout << "[ stereo   ] within 2 mm of the true phantom surface: " << near << " points = " << 100.0 * frac
            << " % of the cloud (table and clutter: " << 100.0 * (1.0 - frac) << " %); "
            << 100.0 * labelled_near / labelled << " % of the phantom returns\n";
  EXPECT_GT(frac, 0.10);
  EXPECT_LT(frac, 0.40);
  // Nearly every phantom return is within 2 mm (sigma is ~0.7-1.3 mm along the ray, less along
  // the normal); the rest is the tail of the noise.
  EXPECT_GT(double(labelled_near) / labelled, 0.90);
  // The table and the clutter dominate the cloud, as with a real camera above the bed.
  EXPECT_GT(count(info, SurfaceLabel::kTable), 2 * labelled);
}

TEST(StereoCamera, DepthNoiseMatchesTheStereoModelAndGrowsWithDistance) {
  const auto& [cloud, info] = default_render();
  const sim::StereoCameraOptions o;
  const Eigen::Vector3d fwd = cloud.viewpoint_orientation * Eigen::Vector3d::UnitZ();
  // Error along the optical axis against the true skin along the same ray, binned by depth.
  constexpr int kBins = 6;
  const double z0 = 0.45, dzb = 0.04;
  double sum_abs[kBins] = {}, sum_z[kBins] = {}, sum_e[kBins] = {};
  std::size_t n[kBins] = {};
  for (std::size_t i = 0; i < cloud.size(); i += 2) {
    if (info.labels[i] != SurfaceLabel::kPhantomSkin) continue;
    const Eigen::Vector3d p = cloud.points[i].cast<double>();
    const Eigen::Vector3d d = (p - o.position).normalized();
    const auto hit = phantom().raycast(o.position, d, 2.0);
    if (!hit) continue;
    const double c = d.dot(fwd);
    const double z = hit->t * c, e = ((p - o.position).norm() - hit->t) * c;
    const int b = static_cast<int>((z - z0) / dzb);
    if (b < 0 || b >= kBins) continue;
    sum_abs[b] += std::abs(e);
    sum_e[b] += e;
    sum_z[b] += z;
    ++n[b];
  }
  double first = -1, last = -1, z_first = 0, z_last = 0;
  for (int b = 0; b < kBins; ++b) {
    if (n[b] < 500) continue;
    const double z = sum_z[b] / n[b], mae = sum_abs[b] / n[b];
    const double expect = std::sqrt(2.0 / kPi) * sim::depth_sigma_m(o, z);  // E|N(0, sigma)|
    std::cout << "[ stereo   ] phantom depth " << z << " m: n " << n[b] << ", mean |error| " << 1e3 * mae
              << " mm (model " << 1e3 * expect << " mm), bias " << 1e3 * sum_e[b] / n[b] << " mm\n";
    EXPECT_NEAR(mae, expect, 0.08 * expect) << "z " << z;
    EXPECT_LT(std::abs(sum_e[b] / n[b]), 0.1 * expect) << "z " << z;
    if (first < 0) {
      first = mae;
      z_first = z;
    }
    last = mae;
    z_last = z;
  }
  ASSERT_GT(z_last - z_first, 0.08) << "the phantom should span a range of depths";
  EXPECT_GT(last, first * 1.25);
  // Quadratic growth: the ratio of errors follows (z_last / z_first)^2.
  EXPECT_NEAR(last / first, (z_last / z_first) * (z_last / z_first), 0.15);
  // About 1.2 mm at 0.6 m with the defaults.
  EXPECT_NEAR(sim::depth_sigma_m(o, 0.6), 0.00124, 0.00005);
}

TEST(StereoCamera, HolesAtGrazingAngles) {
  const auto& [cloud, info] = default_render();
  const sim::StereoCameraOptions o;
  EXPECT_GT(info.dropped_grazing, 1000u);
  // No phantom return beyond the hard cut (angle of the true surface normal to the ray).
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (info.labels[i] != SurfaceLabel::kPhantomSkin) continue;
    const Eigen::Vector3d p = cloud.points[i].cast<double>();
    const Eigen::Vector3d d = (p - o.position).normalized();
    const auto hit = phantom().raycast(o.position, d, 2.0);
    if (!hit) continue;
    ASSERT_LT(std::acos(-d.dot(hit->normal)) * 180.0 / kPi, o.grazing_cut_deg + 1.0) << i;
  }
  // Every 2nd pixel in each direction: the true skin hit, the angle, the pixel's footprint on
  // the skin, and whether the camera returned a point for that pixel.
  // (Flying pixels at the silhouette are returns too, but not of the skin: not counted.)
  std::vector<char> returned(info.pixels, 0);
  for (std::size_t i = 0; i < info.pixel.size(); ++i)
    if (info.labels[i] == SurfaceLabel::kPhantomSkin) returned[static_cast<std::size_t>(info.pixel[i])] = 1;
  const Eigen::Matrix3d R = sim::camera_rotation(o);
  const double f = sim::focal_length_px(o);
  struct Bin {
    double lo, hi, area = 0.0;
    std::size_t rays = 0, points = 0;
  };
  std::vector<Bin> bins = {{0, 30}, {30, 50}, {50, 60}, {60, 70}, {70, 80}, {80, 90}};
  for (int v = 0; v < o.height; v += 2) {
    for (int u = 0; u < o.width; u += 2) {
      const Eigen::Vector3d dc((u + 0.5 - 0.5 * o.width) / f, (v + 0.5 - 0.5 * o.height) / f, 1.0);
      const Eigen::Vector3d d = (R * dc).normalized();
      const auto hit = phantom().raycast(o.position, d, 2.0);
      if (!hit || std::abs(hit->normal.z()) > 0.999) continue;  // skin only, not the end faces
      const double cos_t = std::max(1e-3, -d.dot(hit->normal));
      const double theta = std::acos(std::min(1.0, cos_t)) * 180.0 / kPi;
      // Solid angle of the pixel times range^2 over the cosine: its area on the skin.
      const double omega = std::pow(dc.normalized().z(), 3) / (f * f);
      for (auto& b : bins)
        if (theta >= b.lo && theta < b.hi) {
          ++b.rays;
          b.area += omega * hit->t * hit->t / cos_t;
          b.points += returned[static_cast<std::size_t>(v) * o.width + u];
        }
    }
  }
  for (const auto& b : bins)
    if (b.rays)
      std::cout << "[ stereo   ] skin at " << b.lo << "-" << b.hi << " deg: " << b.rays << " pixels, returned "
                << 100.0 * b.points / b.rays << " %, " << 1e-6 * b.points / b.area << " points per mm^2\n";
  auto returned_frac = [](const Bin& b) { return double(b.points) / std::max<std::size_t>(1, b.rays); };
  auto density = [](const Bin& b) { return b.points / std::max(1e-12, b.area); };
  ASSERT_GT(bins[0].rays, 1000u);
  ASSERT_GT(bins[4].rays, 100u);
  EXPECT_GT(returned_frac(bins[0]), 0.98);
  EXPECT_GT(returned_frac(bins[1]), 0.98);
  EXPECT_LT(returned_frac(bins[4]), 0.6);   // holes rising toward the cut
  EXPECT_LT(returned_frac(bins[5]), 0.01);  // beyond the cut
  EXPECT_LT(density(bins[4]), 0.25 * density(bins[0]));  // fewer points per unit area on the flanks
  // The holes come from the error model, not from the geometry alone.
  sim::StereoCameraOptions nh;
  nh.grazing_onset_deg = 89.0;
  nh.grazing_cut_deg = 90.0;
  nh.dropout_probability = 0.0;
  nh.flying_pixel_probability = 0.0;
  nh.outlier_probability = 0.0;
  sim::StereoRenderInfo ni;
  sim::render_cloud(phantom(), nh, &ni);
  EXPECT_EQ(ni.dropped_random + ni.flying_pixels + ni.outliers, 0u);
  EXPECT_LT(ni.dropped_grazing, 50u);  // surfaces seen edge-on only
  std::cout << "[ stereo   ] skin points with the grazing holes " << count(info, SurfaceLabel::kPhantomSkin)
            << ", without " << count(ni, SurfaceLabel::kPhantomSkin) << "\n";
  EXPECT_GT(count(ni, SurfaceLabel::kPhantomSkin), 1.08 * count(info, SurfaceLabel::kPhantomSkin));
}

TEST(StereoCamera, SameSeedIdenticalDifferentSeedDifferent) {
  const auto& ref = default_render().cloud;
  sim::StereoCameraOptions o;
  o.threads = 1;  // the result does not depend on the number of threads
  const io::PointCloud same = sim::render_cloud(phantom(), o);
  ASSERT_EQ(same.size(), ref.size());
  EXPECT_EQ(std::memcmp(same.points.data(), ref.points.data(), ref.size() * sizeof(Eigen::Vector3f)), 0);
  EXPECT_EQ(same.colors, ref.colors);
  o.seed = 2;
  o.threads = 3;
  const io::PointCloud other = sim::render_cloud(phantom(), o);
  EXPECT_NE(other.size(), 0u);
  std::size_t differ = 0;
  const std::size_t n = std::min(other.size(), ref.size());
  for (std::size_t i = 0; i < n; ++i) differ += other.points[i] != ref.points[i] ? 1 : 0;
  EXPECT_GT(differ, n / 2);
}

TEST(StereoCamera, OptionsAreChecked) {
  sim::StereoCameraOptions o;
  o.width = 0;
  EXPECT_THROW(sim::render_cloud(phantom(), o), UsageError);
  o = {};
  o.look_at = o.position;
  EXPECT_THROW(sim::render_cloud(phantom(), o), UsageError);
  o = {};
  o.up = o.look_at - o.position;
  EXPECT_THROW(sim::render_cloud(phantom(), o), UsageError);
  o = {};
  o.grazing_onset_deg = 85.0;
  EXPECT_THROW(sim::render_cloud(phantom(), o), UsageError);
  o = {};
  o.max_range_m = 0.05;
  EXPECT_THROW(sim::render_cloud(phantom(), o), UsageError);
  // A small camera without clutter, table or floor sees only the phantom.
  o = {};
  o.width = 64;
  o.height = 48;
  o.table = o.floor = o.clutter = false;
  sim::StereoRenderInfo info;
  const auto c = sim::render_cloud(phantom(), o, &info);
  EXPECT_GT(c.size(), 100u);
  EXPECT_EQ(count(info, SurfaceLabel::kTable) + count(info, SurfaceLabel::kFloor) + count(info, SurfaceLabel::kBox), 0u);
  EXPECT_NEAR(sim::focal_length_px(o), 32.0 / std::tan(0.5 * o.fov_h_rad), 1e-9);
}
