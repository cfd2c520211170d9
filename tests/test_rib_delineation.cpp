// Rib delineation (Algorithm 2 and the bisecting search) against the digital phantom's true
// costal margin, with a stiffness probe that reads the phantom's stiffness field averaged over
// a 10 mm touch tip: boundary errors in mm, touch counts, failed touches skipped.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/errors.h"
#include "ribs/lateral_paths.h"
#include "ribs/rib_delineation.h"
#include "sim/phantom.h"
#include "sim/rib_truth.h"

using namespace robus;

namespace {

// Lateral paths on the true skin, head to toe, like the legs of a sagittal serpentine with
// 25 mm bands: rows at fixed z from the patient's right flank to the left one.
std::vector<ribs::LateralPath> phantom_rows(const sim::Phantom& ph) {
  std::vector<ribs::LateralPath> rows;
  int leg = 0;
  for (double z = 0.125; z > -0.14; z -= 0.025, leg += 2) {
    std::vector<Eigen::Vector3d> pts;
    for (double x = 0.12; x >= -0.12 - 1e-9; x -= 0.002) pts.push_back(ph.skin_point(x, z));
    rows.emplace_back(leg, pts);
  }
  return rows;
}

// The mean of the true contact stiffness under a square tip of side `tip` at (x, z), plus a
// small deterministic "noise" so that equal stiffnesses do not tie.
struct FieldProbe {
  const sim::Phantom& ph;
  double tip = 0.010;
  int touches = 0;
  ribs::StiffnessMeasurement operator()(const Eigen::Vector3d& p, const Eigen::Vector3d&, const Eigen::Vector3d&) {
    ribs::StiffnessMeasurement m;
    m.point = p;
    double k = 0.0;
    int n = 0;
    for (double dx = -0.5; dx <= 0.5 + 1e-9; dx += 0.25)
      for (double dz = -0.5; dz <= 0.5 + 1e-9; dz += 0.25, ++n) k += ph.contact_stiffness(p.x() + dx * tip, p.z() + dz * tip);
    m.stiffness_N_per_m = k / n * (1.0 + 0.01 * std::sin(37.0 * ++touches));
    m.r2 = 0.99;
    m.duration_s = 10.0;
    return m;
  }
};

ribs::NormalAt phantom_normals(const sim::Phantom& ph) {
  return [&ph](const Eigen::Vector3d& p) { return ph.skin_normal(p.x(), p.z()); };
}

struct Errors {
  double mean_mm = 0.0, max_mm = 0.0;
  int points = 0;
};

Errors boundary_errors(const sim::Phantom& ph, const ribs::RibDelineation& r) {
  const sim::RibBoundaryTruth truth(ph);
  Errors e;
  for (const auto* side : {&r.left, &r.right})
    for (const auto& p : *side) {
      const double d = std::abs(truth.signed_distance(p)) * 1e3;
      e.mean_mm += d;
      e.max_mm = std::max(e.max_mm, d);
      ++e.points;
    }
  if (e.points) e.mean_mm /= e.points;
  return e;
}

}  // namespace

TEST(RibDelineation, PaperAndBisectFindTheTrueCostalMargin) {
  const sim::Phantom ph;
  const auto rows = phantom_rows(ph);
  ribs::RibDelineationOptions o;
  FieldProbe paper_probe{ph};
  const auto paper = ribs::delineate_ribs(rows, phantom_normals(ph), std::ref(paper_probe), o);
  o.strategy = ribs::Strategy::kBisect;
  FieldProbe bisect_probe{ph};
  const auto bisect = ribs::delineate_ribs(rows, phantom_normals(ph), std::ref(bisect_probe), o);
  const Errors ep = boundary_errors(ph, paper), eb = boundary_errors(ph, bisect);
  std::printf("paper: %d touches, %d boundary points, mean %.2f mm, max %.2f mm\n", paper.probe_count, ep.points,
              ep.mean_mm, ep.max_mm);
  std::printf("bisect: %d touches, %d boundary points, mean %.2f mm, max %.2f mm\n", bisect.probe_count, eb.points,
              eb.mean_mm, eb.max_mm);
  ASSERT_TRUE(paper.start && bisect.start);
  EXPECT_TRUE(paper.complete && bisect.complete);
  // The sternum is the rib reference; the first soft centre is below the xiphoid (z 0.065).
  ASSERT_TRUE(paper.k_rib);
  EXPECT_NEAR(*paper.k_rib, 6000.0, 300.0);
  EXPECT_LT(paper.start->z(), 0.065);
  EXPECT_GE(ep.points, 3);
  EXPECT_GE(eb.points, 3);
  EXPECT_LE(ep.mean_mm, 5.0);
  EXPECT_LE(eb.mean_mm, 3.0);
  // Fewer touches for a boundary ten times finer. (On these 25 mm rows the share is 69 %; on
  // the demo's 35 mm sagittal sweep on the simulated arm it is 53 %: the farther the boundary
  // moves from row to row, the more the paper's fixed steps cost.)
  EXPECT_LE(bisect.probe_count, 0.8 * paper.probe_count);
  EXPECT_LT(eb.mean_mm, 0.5 * ep.mean_mm);
  EXPECT_EQ(paper.failed_count, 0);
  // Every boundary point of the paper strategy is the last soft touch: on the soft side.
  const sim::RibBoundaryTruth truth(ph);
  for (const auto* side : {&paper.left, &paper.right})
    for (const auto& p : *side) EXPECT_GT(truth.signed_distance(p), -0.003) << p.transpose();
  // Left points lie left of the midline, right ones right, head to toe.
  for (std::size_t i = 0; i < paper.left.size(); ++i) {
    EXPECT_LT(paper.left[i].x(), 0.0);
    if (i) {
      EXPECT_LT(paper.left[i].z(), paper.left[i - 1].z());
    }
  }
  for (const auto& p : paper.right) EXPECT_GT(p.x(), 0.0);
}

TEST(RibDelineation, AFailedTouchSkipsItsRowAndTheSearchGoesOn) {
  const sim::Phantom ph;
  const auto rows = phantom_rows(ph);
  FieldProbe field{ph};
  int calls = 0;
  // The 6th touch reads a non-monotonic response, the 12th finds no contact.
  const ribs::StiffnessProber probe = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                                          const Eigen::Vector3d& a) {
    auto m = field(p, n, a);
    ++calls;
    if (calls == 6) m.status = ribs::StiffnessStatus::kNonMonotonic, m.detail = "R^2 0.5";
    if (calls == 12) m.status = ribs::StiffnessStatus::kNoContact, m.detail = "nothing within 60 mm";
    return m;
  };
  const auto r = ribs::delineate_ribs(rows, phantom_normals(ph), probe, {});
  EXPECT_EQ(r.failed_count, 2);
  int failed_rows = 0;
  for (const auto& row : r.rows)
    for (const auto* s : {&row.left, &row.right}) failed_rows += s->status == ribs::RowSide::Status::kFailed;
  EXPECT_EQ(failed_rows, 2);
  int skipped_notes = 0;
  for (const auto& n : r.notes) skipped_notes += n.find("row skipped") != std::string::npos;
  EXPECT_EQ(skipped_notes, 2);
  EXPECT_EQ(r.measurements[5].cls, ribs::PointClass::kFailed);
  EXPECT_TRUE(r.complete);
  EXPECT_GE(r.left.size() + r.right.size(), 1u);  // the other rows still found the boundary
}

TEST(RibDelineation, NoSoftCentreMeansNoBoundary) {
  const sim::Phantom ph;
  const auto rows = phantom_rows(ph);
  const ribs::StiffnessProber rigid = [](const Eigen::Vector3d& p, const Eigen::Vector3d&, const Eigen::Vector3d&) {
    ribs::StiffnessMeasurement m;
    m.point = p;
    m.stiffness_N_per_m = 6000.0;
    m.r2 = 1.0;
    return m;
  };
  const auto r = ribs::delineate_ribs(rows, phantom_normals(ph), rigid, {});
  EXPECT_FALSE(r.start);
  EXPECT_EQ(r.probe_count, static_cast<int>(rows.size()));
  EXPECT_TRUE(r.left.empty() && r.right.empty());
  ribs::RibDelineationOptions bad;
  bad.ratio = 1.5;
  EXPECT_THROW(ribs::delineate_ribs(rows, phantom_normals(ph), rigid, bad), InputError);
}

TEST(RibDelineation, LateralPathOffsetsFollowTheArcFromTheCentre) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= 100; ++i) pts.emplace_back(0.1 - 0.002 * i, 0.1, 0.0);  // right to left, 0.2 m
  const ribs::LateralPath path(3, pts);
  EXPECT_NEAR(path.length_m(), 0.2, 1e-12);
  EXPECT_NEAR(path.centre().x(), 0.0, 1e-12);
  EXPECT_NEAR(path.at(ribs::Side::kLeft, 0.03).x(), -0.03, 1e-12);
  EXPECT_NEAR(path.at(ribs::Side::kRight, 0.03).x(), 0.03, 1e-12);
  EXPECT_NEAR(path.at(ribs::Side::kRight, 0.5).x(), 0.1, 1e-12);  // clamped at the end
  EXPECT_NEAR(path.direction(ribs::Side::kLeft, 0.05).x(), -1.0, 1e-9);
}
