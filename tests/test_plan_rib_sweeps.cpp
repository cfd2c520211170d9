// The rib-aware sweeps on the phantom's skin: the under-rib frame rule and its sign, the
// under-rib sweep through a boundary a few mm caudal of the true costal margin, the soft-tissue
// sweep that never enters the true rib region, the preflight of both, and RIBS.json refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "core/errors.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "plan/mesh_input.h"
#include "plan/rib_sweeps.h"
#include "bench/simulated_bench.h"
#include "scan/preflight.h"
#include "scan/reference_trajectory.h"
#include "scan/robot_loader.h"
#include "scan/scan_config.h"
#include "sim/bmode.h"
#include "sim/bone_shadow.h"
#include "sim/phantom.h"
#include "test_support.h"

using namespace robus;

namespace {

constexpr double kDeg = M_PI / 180.0;

struct Skin {
  io::TriangleMesh mesh;
  mesh::SurfaceMesh surface;
};

// The phantom's true skin inside the demo's planning region (25 mm inside the cut ends), its
// top only (above 5 cm, about what the stereo camera's mesh keeps of the flanks).
const Skin& skin() {
  static const Skin s = [] {
    const sim::Phantom ph;
    const sim::SkinMesh m = ph.skin_mesh(200, 175);
    io::TriangleMesh full{m.vertices, m.normals, m.triangles};
    Skin out;
    out.mesh = plan::clip_mesh_to_box(full, Eigen::AlignedBox3d(Eigen::Vector3d(-0.3, 0.05, -0.15), Eigen::Vector3d(0.3, 0.5, 0.15)));
    out.surface = {out.mesh.vertices, out.mesh.triangles};
    return out;
  }();
  return s;
}

const mesh::MeshSurface& surface() {
  static const mesh::MeshSurface q(skin().mesh.vertices, skin().mesh.triangles, skin().mesh.normals);
  return q;
}

// A boundary as probe-ribs would find it on the demo's sagittal rows (z = 0.036, 0, -0.035):
// on each row and side the point where the true margin has that z, `medial` m toward the
// midline; the first soft centre (0, 0.036) as the start; lateral centres every 35 mm.
plan::RibBoundary synthetic_ribs(double medial = 0.004) {
  const sim::Phantom ph;
  const auto& o = ph.options();
  plan::RibBoundary r;
  for (double z : {0.036, 0.0, -0.035})
    for (int side : {-1, 1}) {
      const double a = side > 0 ? o.margin_a_right : o.margin_a_left;
      const double ax = std::pow((o.xiphoid_z - z) / a, 1.0 / o.margin_gamma);
      if (ax > 0.85 * ph.half_width(z, side > 0)) continue;
      (side > 0 ? r.right : r.left).push_back(ph.skin_point(side * (ax - medial), z));
    }
  r.start = ph.skin_point(0.0, 0.036);
  // The -0.035 row stays soft to 85 % of the half width on both sides: the searches end there.
  r.left_border = ph.skin_point(-0.85 * ph.half_width(-0.035, false), -0.035);
  r.right_border = ph.skin_point(0.85 * ph.half_width(-0.035, true), -0.035);
  for (double z = 0.13; z > -0.13; z -= 0.035) r.lateral_centres.push_back(ph.skin_point(0.0, z));
  return r;
}

// The phantom's true rib region (costal margin from `phantom-sim truth`'s polylines).
plan::RibRegion truth_region() {
  const sim::Phantom ph;
  plan::RibBoundary t;
  t.left = ph.rib_boundary(false);
  t.right = ph.rib_boundary(true);
  return plan::RibRegion(t.chain(), 0.3);
}

std::string write_path(const std::string& name, const std::vector<plan::Leg>& legs, const plan::TransducerPath& path) {
  auto j = plan::path_json(legs, path, {{"test", name}});
  j["provenance"] = provenance().to_json();
  EXPECT_TRUE(io::schema_errors(j, "path").empty());
  return test::write_file(test::scratch_dir("rib_sweeps"), name, j.dump());
}

}  // namespace

TEST(RibSweeps, UnderRibFrameTiltsTheBeamTowardTheHead) {
  // Skin facing up, nominal binormal toward the feet: t = b x n = +x, and -30 deg about t turns
  // n toward the feet, so the beam (-n) leans toward the head by 30 deg.
  const Eigen::Matrix3d R = plan::under_rib_frame(Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitZ(), -30 * kDeg);
  EXPECT_NEAR((R.col(0) - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
  const Eigen::Vector3d beam = -R.col(2);
  EXPECT_NEAR(beam.z(), std::sin(30 * kDeg), 1e-12);
  EXPECT_NEAR(beam.y(), -std::cos(30 * kDeg), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  // Any skin normal and nominal: 30 deg between n and the normal, t kept, frame orthonormal.
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d ns = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Vector3d nominal = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    if (std::abs(ns.dot(nominal)) > 0.95) continue;
    for (double tilt : {-30.0, 0.0, 20.0}) {
      const Eigen::Matrix3d F = plan::under_rib_frame(ns, nominal, tilt * kDeg);
      EXPECT_NEAR(std::acos(std::clamp(F.col(2).dot(ns), -1.0, 1.0)) / kDeg, std::abs(tilt), 1e-5);
      EXPECT_NEAR((F.transpose() * F - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
      EXPECT_NEAR((F.col(1).cross(F.col(2)) - F.col(0)).norm(), 0.0, 1e-12);  // t = b x n
      // b is the nominal projected onto the plane perpendicular to n (unless the nominal is
      // steeper than 90 deg - |tilt| out of the tangent plane).
      const double out_of_plane = std::asin(std::abs(nominal.dot(ns))) / kDeg;
      if (out_of_plane < 85.0 - std::abs(tilt)) {
        const Eigen::Vector3d proj = (nominal - nominal.dot(F.col(2)) * F.col(2)).normalized();
        EXPECT_NEAR((F.col(1) - proj).norm(), 0.0, 1e-9) << out_of_plane;
      }
      // The rotation is about t: t is the tangent-plane t of the untilted frame.
      const Eigen::Matrix3d F0 = plan::under_rib_frame(ns, nominal, 0.0);
      EXPECT_NEAR((F.col(0) - F0.col(0)).norm(), 0.0, 1e-9);
    }
  }
}

TEST(RibSweeps, UnderRibSweepRunsAlongTheBoundaryTilted30Degrees) {
  const sim::Phantom ph;
  const auto ribs = synthetic_ribs();
  plan::UnderRibOptions o;
  o.path.normal_smoothing_m = 0.015;
  const auto sweep = plan::plan_under_rib(skin().surface, surface(), ribs, o);
  const auto chain = ribs.chain();
  ASSERT_EQ(chain.size(), 5u);  // left 2 (z = 0.036, 0) reversed, start, right 2 (the -0.035 row is past 85 %)
  EXPECT_EQ(sweep.legs.size(), chain.size() - 1);
  EXPECT_LT(sweep.max_snap_distance_m, 0.004);
  EXPECT_NEAR(sweep.tilt_min_deg, 30.0, 1e-6);
  EXPECT_NEAR(sweep.tilt_max_deg, 30.0, 1e-6);
  const auto truth = truth_region();
  double lean = 0.0, worst_true_normal = 0.0, max_off = 0.0, min_d = 1e9, max_d = -1e9;
  for (const auto& w : sweep.path.waypoints) {
    const Eigen::Matrix3d R = w.orientation.toRotationMatrix();
    const Eigen::Vector3d t = R.col(0), b = R.col(1), n = R.col(2);
    EXPECT_NEAR(b.dot(n), 0.0, 1e-9);
    EXPECT_NEAR((b.cross(n) - t).norm(), 0.0, 1e-9);
    const Eigen::Vector3d ns = ph.skin_normal(w.position.x(), w.position.z());
    worst_true_normal = std::max(worst_true_normal, std::abs(std::acos(std::clamp(n.dot(ns), -1.0, 1.0)) / kDeg - 30.0));
    lean += (-n).z() - (-ns).z();  // how much more the beam points to the head than the skin's inward normal
    max_off = std::max(max_off, plan::polyline_distance(chain, w.position));
    const double d = truth.signed_distance(w.position);
    min_d = std::min(min_d, d);
    max_d = std::max(max_d, d);
    EXPECT_FALSE(ph.over_ribs(w.position.x(), w.position.z())) << w.position.transpose();
    EXPECT_DOUBLE_EQ(w.force_N, 15.0);
  }
  lean /= static_cast<double>(sweep.path.waypoints.size());
  std::printf("under-rib: %zu waypoints, %.3f m; tilt vs the true skin normal 30 +- %.2f deg; beam %.3f more "
              "toward the head; <= %.1f mm from the boundary chain; %.1f..%.1f mm caudal of the true margin\n",
              sweep.path.waypoints.size(), sweep.path.length_m, worst_true_normal, lean, 1e3 * max_off, 1e3 * min_d,
              1e3 * max_d);
  EXPECT_LT(worst_true_normal, 6.0);  // the 15 mm smoothing over the ridge along the costal margin
  EXPECT_GT(lean, 0.25);
  EXPECT_LT(max_off, 0.004);
  EXPECT_GT(min_d, 0.0);
  EXPECT_LT(max_d, 0.032);  // the start point, 29 mm below the xiphoid
  EXPECT_NEAR(sweep.path.duration_s, sweep.path.length_m / 0.01, 1e-9);

  // Without smoothing, n is 30 deg from the mesh's interpolated normal, which is within ~1.5 deg of
  // the true one.
  o.path.normal_smoothing_m = 0.0;
  const auto raw = plan::plan_under_rib(skin().surface, surface(), ribs, o);
  double raw_worst = 0.0;
  for (const auto& w : raw.path.waypoints) {
    const Eigen::Vector3d n = w.orientation * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d ns = ph.skin_normal(w.position.x(), w.position.z());
    raw_worst = std::max(raw_worst, std::abs(std::acos(std::clamp(n.dot(ns), -1.0, 1.0)) / kDeg - 30.0));
  }
  std::printf("under-rib without smoothing: tilt vs the true skin normal 30 +- %.2f deg\n", raw_worst);
  EXPECT_LT(raw_worst, 2.5);
  o.path.normal_smoothing_m = 0.015;

  // Tilt 0: the perpendicular sweep over the same boundary, n = the surface normal.
  o.tilt_rad = 0.0;
  const auto flat = plan::plan_under_rib(skin().surface, surface(), ribs, o);
  EXPECT_LT(flat.tilt_max_deg, 1e-5);
  ASSERT_EQ(flat.path.waypoints.size(), sweep.path.waypoints.size());
  EXPECT_NEAR((flat.path.waypoints[7].position - sweep.path.waypoints[7].position).norm(), 0.0, 1e-12);

  // The offset moves the sweep caudally, perpendicular to the boundary.
  o.offset_m = 0.02;
  const auto shifted = plan::plan_under_rib(skin().surface, surface(), ribs, o);
  double dmin = 1e9;
  for (const auto& w : shifted.path.waypoints) dmin = std::min(dmin, truth.signed_distance(w.position));
  std::printf("under-rib with a 20 mm offset: >= %.1f mm caudal of the true margin\n", 1e3 * dmin);
  EXPECT_GT(dmin, 0.015);
}

TEST(RibSweeps, SoftTissueSweepNeverEntersTheTrueRibRegion) {
  const sim::Phantom ph;
  const auto ribs = synthetic_ribs();
  plan::SoftTissueOptions o;
  o.serpentine = plan::transverse_axes(0.035);
  o.serpentine.band_metric = plan::SerpentineOptions::BandMetric::kSurface;
  o.path.normal_smoothing_m = 0.015;
  const auto sweep = plan::plan_soft_tissue(skin().surface, surface(), ribs, o);
  const auto truth = truth_region();
  const auto c = plan::path_clearance(sweep.path, truth, o.face_half_length_m);
  const auto own = sweep.clearance;
  int face_over_ribs = 0;
  double mean_normal_error = 0.0;
  for (const auto& w : sweep.path.waypoints) {
    const Eigen::Matrix3d R = w.orientation.toRotationMatrix();
    EXPECT_FALSE(ph.over_ribs(w.position.x(), w.position.z())) << w.position.transpose();
    for (double k : {-1.0, 1.0}) {
      const Eigen::Vector3d e = w.position + k * o.face_half_length_m * R.col(0);
      face_over_ribs += ph.over_ribs(e.x(), e.z());
    }
    // n = the (smoothed) surface normal, b = head to toe projected.
    EXPECT_LT(R.col(1).z(), -0.5);
    const double a = std::acos(std::clamp(R.col(2).dot(ph.skin_normal(w.position.x(), w.position.z())), -1.0, 1.0)) / kDeg;
    EXPECT_LT(a, 6.0);
    mean_normal_error += a / static_cast<double>(sweep.path.waypoints.size());
  }
  EXPECT_LT(mean_normal_error, 2.0);
  std::printf("soft-tissue: %d pieces of %d legs (%d removed, %d detours), %.2f of %.2f m kept; to the true margin: "
              "waypoints >= %.1f mm (mean %.1f), faces >= %.1f mm; to the RIBS boundary: faces >= %.1f mm\n",
              sweep.kept_pieces, sweep.full_lateral_legs, sweep.removed_legs, sweep.detours,
              sweep.kept_lateral_length_m, sweep.full_lateral_length_m, 1e3 * c.min_centre_m, 1e3 * c.mean_centre_m,
              1e3 * c.min_face_m, 1e3 * own.min_face_m);
  EXPECT_EQ(c.waypoints_inside, 0);
  EXPECT_EQ(face_over_ribs, 0);
  EXPECT_GE(c.min_face_m, 0.001);
  EXPECT_GE(own.min_face_m, 0.0);
  // The cut is tight: the sweep reaches the boundary, and keeps most of the soft tissue.
  EXPECT_LT(own.min_centre_m, 0.03);
  EXPECT_GE(sweep.kept_pieces, 6);
  EXPECT_LT(sweep.kept_lateral_length_m, 0.8 * sweep.full_lateral_length_m);
  EXPECT_GT(sweep.kept_lateral_length_m, 0.35 * sweep.full_lateral_length_m);
  for (std::size_t i = 1; i < sweep.path.waypoints.size(); ++i)  // one continuous path
    EXPECT_LT((sweep.path.waypoints[i].position - sweep.path.waypoints[i - 1].position).norm(), 0.0035);
}

// How much of a lesion's extent across a sweep's image sheets they cover: the sheets (the y_p = 0
// plane of the curvilinear probe, its 60 degree sector and 15 cm depth) that cut the sphere, binned
// by their offset from its centre in 1 mm bins; the fraction of the diameter's bins with a sheet.
double swept_fraction(const plan::TransducerPath& path, const sim::Lesion& lesion) {
  const sim::ProbeGeometry g;
  const double r = 0.5 * lesion.diameter;
  std::vector<char> bins(static_cast<std::size_t>(std::ceil(2e3 * r)), 0);
  for (const auto& w : path.waypoints) {
    const Eigen::Matrix3d R = w.orientation.toRotationMatrix();
    const Eigen::Vector3d d = lesion.center - w.position;
    const double u = d.dot(R.col(0)), depth = g.radius_m - d.dot(R.col(2)), offset = d.dot(R.col(1));
    const double range = std::hypot(u, depth);
    if (std::abs(offset) >= r || std::abs(std::atan2(u, depth)) > 0.5 * g.fov_rad) continue;
    if (range < g.radius_m || range > g.radius_m + g.depth_m) continue;
    bins[std::min(bins.size() - 1, static_cast<std::size_t>((offset + r) * 1e3))] = 1;
  }
  double covered = 0.0;
  for (char b : bins) covered += b;
  return covered / static_cast<double>(bins.size());
}

TEST(RibSweeps, SubcostalFansImageTheLesionOnTheMargin) {
  const sim::Phantom ph;
  const auto ribs = synthetic_ribs();
  const auto truth = truth_region();
  plan::SoftTissueOptions o;
  o.serpentine.band_metric = plan::SerpentineOptions::BandMetric::kSurface;
  o.path.normal_smoothing_m = 0.015;
  const auto plain = plan::plan_soft_tissue(skin().surface, surface(), ribs, o);
  o.fan.tilt_rad = 30.0 * kDeg;
  const auto fanned = plan::plan_soft_tissue(skin().surface, surface(), ribs, o);
  ASSERT_GE(fanned.fans.size(), 4u);
  EXPECT_TRUE(plain.fans.empty());
  const auto& w = fanned.path.waypoints;
  ASSERT_EQ(w.size(), plain.path.waypoints.size() + fanned.fans.size() * 60);  // 30 steps out, 30 back
  EXPECT_NEAR(fanned.path.duration_s - plain.path.duration_s, 6.0 * fanned.fans.size(), 1e-6);
  EXPECT_DOUBLE_EQ(fanned.path.length_m, plain.path.length_m);
  for (std::size_t i = 1; i < w.size(); ++i) {
    ASSERT_GT(w[i].t_s, w[i - 1].t_s);
    const double turn = w[i].orientation.angularDistance(w[i - 1].orientation);
    if (w[i].position == w[i - 1].position) {
      EXPECT_LE(turn / (w[i].t_s - w[i - 1].t_s), 10.0 * kDeg + 1e-9);
    }
  }
  for (const auto& f : fanned.fans) {
    const Eigen::Quaterniond q0 = w[f.pivot].orientation;
    ASSERT_LT(f.pivot + 60, w.size());
    const auto& deepest = w[f.pivot + 30];
    // The face stays put, caudal of the boundary, and the beam turns 30 deg about t toward the ribs:
    // 6 cm down it is inside the true rib region (under the costal margin).
    EXPECT_EQ(deepest.position, w[f.pivot].position);
    EXPECT_GE(f.face_distance_m, 0.0);
    EXPECT_LT(f.face_distance_m, 0.008);
    EXPECT_NEAR(deepest.orientation.angularDistance(q0), 30.0 * kDeg, 1e-9);
    EXPECT_LT((deepest.orientation * Eigen::Vector3d::UnitX() - q0 * Eigen::Vector3d::UnitX()).norm(), 1e-9);
    const Eigen::Vector3d beam = -(deepest.orientation * Eigen::Vector3d::UnitZ()), upright = -(q0 * Eigen::Vector3d::UnitZ());
    const double gained = truth.signed_distance(deepest.position + 0.06 * upright) -
                          truth.signed_distance(deepest.position + 0.06 * beam);
    EXPECT_GT(gained, 0.015) << "fan at waypoint " << f.pivot;  // 6 cm x tan 30 = 35 mm along b
    EXPECT_EQ(w[f.pivot + 60].orientation.angularDistance(q0) < 1e-9, true);
    EXPECT_LT(truth.signed_distance(w[f.pivot].position), 0.03);
  }
  // The 20 mm metastasis straddles the costal margin 6 cm deep: the upright sheets reach only part
  // of it, the fans sweep it whole.
  const sim::Lesion* metastasis = nullptr;
  for (const auto& l : ph.lesions())
    if (l.name == "hepatic_metastasis") metastasis = &l;
  ASSERT_NE(metastasis, nullptr);
  const double before = swept_fraction(plain.path, *metastasis), after = swept_fraction(fanned.path, *metastasis);
  std::printf("subcostal fans: %zu fans, %.0f s added; the metastasis on the margin swept %.0f %% -> %.0f %%\n",
              fanned.fans.size(), fanned.path.duration_s - plain.path.duration_s, 100 * before, 100 * after);
  EXPECT_GE(after, 0.9);
  EXPECT_GT(after, before + 0.2);
  // The rest of the path is the plain sweep, shifted in time.
  const auto c = plan::path_clearance(fanned.path, truth, o.face_half_length_m);
  EXPECT_EQ(c.waypoints_inside, 0);
  EXPECT_GE(c.min_face_m, 0.001);
}

TEST(RibSweeps, BothSweepsPassTheExecuteScanPreflight) {
  const auto ribs = synthetic_ribs();
  plan::UnderRibOptions uo;
  uo.path.normal_smoothing_m = 0.015;
  const auto under = plan::plan_under_rib(skin().surface, surface(), ribs, uo);
  plan::SoftTissueOptions so;
  so.serpentine.band_metric = plan::SerpentineOptions::BandMetric::kSurface;
  so.path.normal_smoothing_m = 0.015;
  so.fan.tilt_rad = 30.0 * kDeg;  // the fans' tilted poses are reachable too
  const auto soft = plan::plan_soft_tissue(skin().surface, surface(), ribs, so);
  const scan::ScanConfig config = bench::default_bench_scan_config();
  const auto model = scan::load_robot_model("", config);
  for (const auto& [name, legs, path] :
       {std::tuple{"under-rib.json", &under.legs, &under.path}, std::tuple{"soft-tissue.json", &soft.legs, &soft.path}}) {
    const auto file = write_path(name, *legs, *path);
    const auto ref = scan::read_path_reference(file, config.safety.force_cap_N);
    scan::PreflightResult pre;
    EXPECT_NO_THROW(pre = scan::preflight(model, ref, config, bench::SimulatedBenchConfig().initial_q)) << name;
    std::printf("%s: preflight %d poses, worst %.2f mm, joint margin %.3f rad\n", name, pre.poses_checked,
                1e3 * pre.worst_position_error_m, pre.min_joint_margin_rad);
    EXPECT_GT(pre.poses_checked, 10);
  }
}

TEST(RibRegion, SignedDistanceInsideOutsideAndBeyondTheEnds) {
  // A V with its apex at the head, as the costal arches: rib region above.
  const plan::RibRegion r({{-0.05, 0.1, -0.05}, {0.0, 0.1, 0.0}, {0.05, 0.1, -0.05}}, 0.2);
  EXPECT_TRUE(r.contains({0.0, 0.0, 0.01}));
  EXPECT_FALSE(r.contains({0.0, 0.0, -0.01}));
  EXPECT_NEAR(r.signed_distance({0.0, 0.3, -0.01}), 0.01 * std::sqrt(0.5), 1e-12);  // y does not count
  EXPECT_NEAR(r.signed_distance({0.0, 0.1, 0.02}), -0.02, 1e-12);
  // Extended along the end segments to |x| = 0.2: z = -|x| out there.
  EXPECT_TRUE(r.contains({0.15, 0.0, -0.14}));
  EXPECT_FALSE(r.contains({0.15, 0.0, -0.16}));
  EXPECT_TRUE(r.contains({-0.19, 0.0, -0.18}));
  EXPECT_EQ(r.extended_chain().size(), 5u);
  // An end segment turning back toward the midline is extended horizontally.
  const plan::RibRegion h({{-0.05, 0, 0.0}, {0.0, 0, 0.02}, {0.06, 0, 0.0}, {0.05, 0, -0.02}}, 0.2);
  EXPECT_NEAR(h.extended_chain().back().z(), -0.02, 1e-12);
  EXPECT_NEAR(h.extended_chain().back().x(), 0.2, 1e-12);
  EXPECT_THROW(plan::RibRegion({{0, 0, 0}}, 0.2), std::invalid_argument);
}

TEST(RibBoundary, ReadsTheFixtureAndRefusesBadFiles) {
  const std::string fixture = std::string(ROBUS_EXAMPLES_DIR) + "/ribs/demo-ribs.json";
  const auto r = plan::read_rib_boundary(fixture);
  EXPECT_EQ(r.left.size(), 1u);
  EXPECT_EQ(r.right.size(), 2u);
  ASSERT_TRUE(r.start.has_value());
  EXPECT_EQ(r.chain().size(), 4u);
  EXPECT_TRUE(r.left_border.has_value() && r.right_border.has_value());  // both searches ended at a border row
  EXPECT_EQ(r.region_chain().size(), 6u);
  EXPECT_EQ(r.lateral_centres.size(), 8u);
  const auto doc = io::read_json_file(fixture);
  const auto& dir = test::scratch_dir("rib_sweeps");
  auto expect_refused = [&](const nlohmann::json& bad, const std::string& name, const std::string& fragment) {
    const auto p = test::write_file(dir, name, bad.dump());
    try {
      plan::read_rib_boundary(p);
      ADD_FAILURE() << name << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  auto no_boundary = doc;
  no_boundary.erase("boundary");
  expect_refused(no_boundary, "no-boundary.json", "boundary");
  auto one = doc;
  one["boundary"]["left"] = nlohmann::json::array();
  one["boundary"]["right"] = nlohmann::json::array({doc["boundary"]["right"][0]});
  one["boundary"]["start_m"] = nullptr;
  expect_refused(one, "one-point.json", "at least 2");
  auto bad_point = doc;
  bad_point["boundary"]["right"][0] = {0.1, 0.2};
  expect_refused(bad_point, "short-point.json", "schema");
  // 1e999 is what a JSON writer makes of infinity; it parses as inf.
  const std::string text = doc.dump();
  const auto pos = text.find("\"right\":[[") + 10;
  const std::string inf = text.substr(0, pos) + "1e999" + text.substr(text.find(',', pos));
  const auto p = test::write_file(dir, "infinite.json", inf);
  try {
    plan::read_rib_boundary(p);
    ADD_FAILURE() << "infinite.json was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("infinite.json"), std::string::npos) << e.what();
  }
}

// What the probe sees along the planned sweeps (poses pressed 3 mm into the skin, no arm): the
// fraction of the fan beneath bone (the phantom's geometric shadow truth), tilted and
// perpendicular, through the boundary points and 30 mm caudal of them.
TEST(RibSweeps, ShadowedFanAlongThePlannedSweeps) {
  const sim::Phantom ph;
  const sim::ProbeGeometry g;
  const sim::BModeSimulator bmode(ph, g);
  const auto ribs = synthetic_ribs();
  auto shadowed = [&](double tilt_deg, double offset) {
    plan::UnderRibOptions o;
    o.tilt_rad = tilt_deg * kDeg;
    o.offset_m = offset;
    o.path.normal_smoothing_m = 0.015;
    const auto sweep = plan::plan_under_rib(skin().surface, surface(), ribs, o);
    long fan = 0, shadow = 0;
    for (std::size_t i = 0; i < sweep.path.waypoints.size(); i += 4) {
      const auto& w = sweep.path.waypoints[i];
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.linear() = w.orientation.toRotationMatrix();
      pose.translation() = w.position - 0.003 * pose.linear().col(2);
      const auto t = sim::bone_shadow_truth(ph, g, pose, bmode.image_to_probe(), bmode.spacing_x_m(), g.width_px, g.height_px);
      for (std::size_t k = 0; k < t.fan.size(); ++k) {
        fan += t.fan[k] != 0;
        shadow += t.fan[k] && t.shadow[k];
      }
    }
    return fan > 0 ? static_cast<double>(shadow) / fan : 0.0;
  };
  const double tilted = shadowed(-30, 0.0), perpendicular = shadowed(0, 0.0);
  const double tilted_30 = shadowed(-30, 0.03), perpendicular_30 = shadowed(0, 0.03), feet = shadowed(30, 0.0);
  std::printf("shadowed fan (truth): through the boundary points tilt -30 %.1f %%, 0 %.1f %%, +30 %.1f %%; 30 mm "
              "caudal: tilt -30 %.1f %%, 0 %.1f %%\n",
              100 * tilted, 100 * perpendicular, 100 * feet, 100 * tilted_30, 100 * perpendicular_30);
  // On this phantom the ribs lie 14-26 mm under the skin right from the margin: from a few mm
  // caudal, a beam aimed 30 deg toward the head meets the first rib.
  EXPECT_GT(tilted, perpendicular + 0.1);
  EXPECT_LT(feet, perpendicular);
  // 30 mm caudal the tilted beam passes beneath the rib layer.
  EXPECT_LT(tilted_30, tilted - 0.2);
  EXPECT_LT(tilted_30, perpendicular_30);
}
