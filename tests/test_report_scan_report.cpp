// scan-report's library: the figures of report.json come from the session's files as they are
// (the summary's force error, the trim's reductions, the lesion's bounding box), beside the
// paper's; a session without some stages names what is missing; malformed input names the file;
// decimation keeps the extremes; a 10-minute 1 kHz scan makes a page of bounded size quickly.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>

#include "core/errors.h"
#include "core/provenance.h"
#include "force/pod_series.h"
#include "io/json_schema.h"
#include "io/mesh_io.h"
#include "io/session.h"
#include "report/decimation.h"
#include "report/figures.h"
#include "report/mesh_view.h"
#include "report/scan_report.h"
#include "report/svg_chart.h"
#include "test_support.h"

using namespace robus;
namespace fs = std::filesystem;

namespace {

nlohmann::json prov(const std::string& tool) {
  return {{"tool", tool}, {"version", "0.1.0"}, {"command_line", tool + " fixture"}, {"created_utc", "2026-01-01T00:00:00Z"}};
}

void write_json(const fs::path& dir, const std::string& name, const nlohmann::json& j) {
  test::write_file(dir, name, j.dump(2));
}

// A scan session of `seconds` at `rate_hz`: probe pose, wrench, commands with the projected-error
// channels (NaN before the follow phase at 1 s), seeded noise.
io::Session scan_session(double seconds, double rate_hz, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const std::size_t n = static_cast<std::size_t>(seconds * rate_hz);
  io::Session s;
  io::PoseStream pose;
  io::WrenchStream wrench;
  io::CommandStream cmd;
  Eigen::MatrixXd pe(n, 3), oe(n, 3), fe(n, 3), fd(n, 3), ph(n, 1);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    pose.t.push_back(t);
    pose.position.emplace_back(0.01 * std::sin(t), 0.1, 0.001 * t);
    pose.orientation.push_back(Eigen::Quaterniond::Identity());
    pose.status.push_back(1);
    wrench.t.push_back(t);
    const double f = t < 1.0 ? 0.0 : 15.0 + noise(rng);
    wrench.force.emplace_back(0.1 * noise(rng), -f, 0.1 * noise(rng));
    wrench.torque.emplace_back(0, 0, 0);
    cmd.t.push_back(t);
    const bool follow = t >= 1.0;
    const Eigen::Index r = static_cast<Eigen::Index>(i);
    for (int k = 0; k < 3; ++k) {
      pe(r, k) = follow ? 0.002 * noise(rng) : NAN;
      oe(r, k) = follow ? 0.5 * noise(rng) : NAN;
      fe(r, k) = follow ? 0.3 * noise(rng) : NAN;
    }
    fd.row(r) << 0.0, follow ? -15.0 : 0.0, 0.0;
    ph(r, 0) = follow ? 4 : 1;
  }
  cmd.channels["position_error"] = pe;
  cmd.channels["orientation_error"] = oe;
  cmd.channels["force_error"] = fe;
  cmd.channels["desired_force"] = fd;
  cmd.channels["phase"] = ph;
  for (const auto& [name, m] : cmd.channels) cmd.units[name] = "fixture";
  s.probe_pose = std::move(pose);
  s.wrench = std::move(wrench);
  s.commands = std::move(cmd);
  return s;
}

// The summary execute-scan would write, with the given force error means.
nlohmann::json scan_summary(const Eigen::Vector3d& force_mean) {
  auto v = [](double x, double y, double z) { return nlohmann::json::array({x, y, z}); };
  return {{"format", "robus-scan-summary"},
          {"source", "path"},
          {"input", "fixture.json"},
          {"completed", true},
          {"safety_stop", false},
          {"position_error_mean_m", v(0.001, 0.002, 0.003)},
          {"position_error_p95_m", v(0.002, 0.004, 0.006)},
          {"orientation_error_mean_deg", v(0.4, 0.5, 0.6)},
          {"orientation_error_p95_deg", v(1, 1, 1)},
          {"force_error_mean_N", v(force_mean.x(), force_mean.y(), force_mean.z())},
          {"force_error_p95_N", v(1, 1, 1)},
          {"peak_force_N", 17.5},
          {"duration_s", 10.0},
          {"cycles", 10000},
          {"safety_events", nlohmann::json::array()},
          {"provenance", prov("execute-scan")}};
}

nlohmann::json lesion_report(double bbox_cm3) {
  return {{"input", "scan-soft-tissue-volume.mha"}, {"seed_mm", {0, 0, 0}},  {"imaged", true}, {"voxels", 1000},
          {"mask_volume_cm3", 4.1},                 {"bbox_volume_cm3", bbox_cm3}, {"equivalent_diameter_mm", 19.8},
          {"centroid_mm", {1, 2, 3}},               {"touches_roi_boundary", false}, {"provenance", prov("segment-lesion")}};
}

nlohmann::json trim_report(double full_s, double trimmed_s, double full_m, double trimmed_m) {
  return {{"full_time_s", full_s},
          {"trimmed_time_s", trimmed_s},
          {"time_reduction_pct", 100.0 * (1.0 - trimmed_s / full_s)},
          {"full_distance_m", full_m},
          {"trimmed_distance_m", trimmed_m},
          {"distance_reduction_pct", 100.0 * (1.0 - trimmed_m / full_m)},
          {"kept", nlohmann::json::array()},
          {"removed", nlohmann::json::array()},
          {"bridges", nlohmann::json::array()},
          {"coverage", nlohmann::json::array()},
          {"input", "freehand.h5"},
          {"output", "trimmed.h5"},
          {"options", nlohmann::json::object()},
          {"provenance", prov("trim-scan")}};
}

// A PNG signature and some bytes: what the page embeds as a data URI (it does not decode it).
const std::string kPng = std::string("\x89PNG\r\n\x1a\n", 8) + "fixture";

const nlohmann::json* find(const nlohmann::json& report, const std::string& name, const std::string& subject,
                           const std::string& component = "") {
  for (const auto& f : report["figures"])
    if (f["name"] == name && f["subject"] == subject &&
        (component.empty() ? f["component"].is_null() : f["component"] == component))
      return &f;
  return nullptr;
}

report::Report build(const fs::path& dir) {
  report::ReportOptions o;
  o.session_dir = dir.string();
  return report::build_report(o);
}

// The replay session: a short synthetic exam, its POD, a trim report, a replay and its summary.
fs::path replay_fixture() {
  const fs::path dir = test::scratch_dir("report") / "replay";
  if (fs::exists(dir / "replay.json")) return dir;
  fs::create_directories(dir);
  io::Session exam = scan_session(6.0, 1000.0, 1);
  exam.commands.reset();
  io::write_session((dir / "freehand.h5").string(), exam, true);
  force::ForceSeries fs_;
  fs_.t = exam.wrench->t;
  fs_.force = exam.wrench->force;
  const auto pod = force::extract_pod(fs_, {});
  force::write_pod_series((dir / "pod.h5").string(), pod, "freehand.h5", true);
  auto summary = force::summarize(pod);
  summary["input"] = "freehand.h5";
  summary["provenance"] = prov("pod-extract");
  write_json(dir, "pod.json", summary);
  write_json(dir, "trim.json", trim_report(362.0, 181.0, 20.0, 4.0));
  io::write_session((dir / "replay.h5").string(), scan_session(8.0, 100.0, 2), true);
  write_json(dir, "replay.json", scan_summary({0.11, 0.22, 0.33}));
  write_json(dir, "replay-lesion.json", lesion_report(7.5));
  test::write_file(dir, "replay-lesion.png", kPng);
  return dir;
}

}  // namespace

TEST(ScanReport, FiguresAreTheSessionsOwnBesideThePapers) {
  const report::Report r = build(replay_fixture());
  EXPECT_TRUE(io::schema_errors(r.json, "scan-report").empty());
  // The replay's force error is the summary's, per axis, with the paper's 0.20 / 0.28 / 2.20 N.
  const double want[3] = {0.11, 0.22, 0.33}, paper[3] = {0.20, 0.28, 2.20};
  const char* axes[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const auto* f = find(r.json, "force_error_mean_N", "replay", axes[k]);
    ASSERT_NE(f, nullptr) << axes[k];
    EXPECT_DOUBLE_EQ((*f)["value"].get<double>(), want[k]);
    EXPECT_DOUBLE_EQ((*f)["paper"].get<double>(), paper[k]);
    EXPECT_EQ((*f)["source"], "replay.json");
  }
  const auto* pos = find(r.json, "position_error_mean_m", "replay", "x");
  ASSERT_NE(pos, nullptr);
  EXPECT_DOUBLE_EQ((*pos)["paper"].get<double>(), 0.0070);  // the paper's 0.70 cm, in m
  // The trim's reductions: 362 s -> 181 s is 50 %, 20 m -> 4 m is 80 %; the paper's 52.5 % and 88.9 %.
  const auto* tt = find(r.json, "trim_time_reduction_pct", "freehand");
  const auto* td = find(r.json, "trim_distance_reduction_pct", "freehand");
  ASSERT_TRUE(tt && td);
  EXPECT_NEAR((*tt)["value"].get<double>(), 50.0, 1e-9);
  EXPECT_NEAR((*td)["value"].get<double>(), 80.0, 1e-9);
  EXPECT_DOUBLE_EQ((*tt)["paper"].get<double>(), 52.5);
  EXPECT_DOUBLE_EQ((*td)["paper"].get<double>(), 88.9);
  // POD: sigma_mean_N is pod.json's, beside 13.90 / 0.12 / 0.03 N.
  const auto* s1 = find(r.json, "sigma_mean_N", "freehand", "sigma1");
  ASSERT_NE(s1, nullptr);
  EXPECT_DOUBLE_EQ((*s1)["paper"].get<double>(), 13.90);
  EXPECT_GT((*s1)["value"].get<double>(), 10.0);  // the fixture pushes about 15 N along one axis
  // The lesion's volume is segment-lesion's minimum bounding box; the replay has no paper value.
  const auto* lv = find(r.json, "lesion_volume_cm3", "replay");
  ASSERT_NE(lv, nullptr);
  EXPECT_DOUBLE_EQ((*lv)["value"].get<double>(), 7.5);
  EXPECT_TRUE((*lv)["paper"].is_null());
  // Every input's provenance is carried; the report's own is there.
  bool pod_prov = false;
  for (const auto& in : r.json["inputs"])
    if (in["file"] == "pod.json") pod_prov = in["provenance"]["tool"] == "pod-extract";
  EXPECT_TRUE(pod_prov);
  EXPECT_TRUE(r.json["provenance"].contains("tool"));
  // Every section of the page is there, with the charts.
  for (const auto& id : report::section_ids())
    EXPECT_NE(r.html.find("<section class=\"rs\" id=\"" + id + "\""), std::string::npos) << id;
  EXPECT_NE(r.html.find("Singular values of the contact-force snapshot matrix"), std::string::npos);
  EXPECT_NE(r.html.find("Force-space force error"), std::string::npos);
  EXPECT_NE(r.html.find("data:image/png;base64,"), std::string::npos);
  EXPECT_EQ(r.html.find("http://cdn"), std::string::npos);
}

TEST(ScanReport, APartialSessionNamesWhatIsMissing) {
  const fs::path out = test::scratch_dir("report") / "partial";
  const fs::path dir = out / "replay";   // a session of Makefile.pipeline: OUT/replay
  fs::create_directories(dir);
  io::write_session((dir / "replay.h5").string(), scan_session(4.0, 100.0, 3), true);
  write_json(dir, "replay.json", scan_summary({0.1, 0.2, 0.3}));
  const report::Report r = build(dir);
  EXPECT_EQ(r.json["experiments"], nlohmann::json::array({"replay"}));
  std::vector<std::string> missing;
  for (const auto& m : r.json["missing"]) missing.push_back(m["file"]);
  for (const char* f : {"freehand.h5", "pod.h5", "pod.json", "trimmed.h5", "trim.json", "compare.json", "compare.png",
                        "replay-lesion.json"})
    EXPECT_NE(std::find(missing.begin(), missing.end(), f), missing.end()) << f;
  // Only the replay experiment's files: the autonomous session is another directory.
  EXPECT_EQ(std::find(missing.begin(), missing.end(), "mesh.ply"), missing.end());
  for (const auto& m : r.json["missing"])
    EXPECT_EQ(m["make_command"],
              "make -f Makefile.pipeline OUT=" + out.string() + " " + (dir / m["file"].get<std::string>()).string());
  // A directory that is not a session of Makefile.pipeline gets the tool that makes the file.
  const fs::path lab = test::scratch_dir("report") / "lab-exam-3";
  fs::create_directories(lab);
  fs::copy_file(dir / "replay.h5", lab / "replay.h5", fs::copy_options::overwrite_existing);
  fs::copy_file(dir / "replay.json", lab / "replay.json", fs::copy_options::overwrite_existing);
  // Named: a range-for over a member of build()'s temporary would outlive it (ASan: use after free).
  const report::Report lab_report = build(lab);
  for (const auto& m : lab_report.json["missing"]) {
    if (m["file"] == "trim.json") {
      EXPECT_EQ(m["make_command"], "trim-scan freehand.h5 --report");
    }
  }
  // The page says so in every section that lacks its input, and still has every section.
  EXPECT_NE(r.html.find("<li><code>pod.h5</code> &mdash; "), std::string::npos);
  EXPECT_NE(r.html.find("<b>not in this session:</b> the patient mesh"), std::string::npos);
  for (const auto& id : report::section_ids())
    EXPECT_NE(r.html.find("id=\"" + id + "\""), std::string::npos) << id;
  EXPECT_NE(find(r.json, "force_error_mean_N", "replay", "y"), nullptr);
  EXPECT_EQ(find(r.json, "sigma_mean_N", "freehand", "sigma1"), nullptr);
}

TEST(ScanReport, AutonomousSweepsCarryThePapersValues) {
  const fs::path dir = test::scratch_dir("report") / "autonomous";
  fs::create_directories(dir);
  io::write_session((dir / "scan-soft-tissue.h5").string(), scan_session(5.0, 100.0, 4), true);
  write_json(dir, "scan-soft-tissue.json", scan_summary({0.3, 0.9, 0.2}));
  write_json(dir, "scan-soft-tissue-lesion.json", lesion_report(6.1));
  // The rib boundary sweep missed the lesion (segment-lesion --not-imaged-ok).
  nlohmann::json missed = lesion_report(0.0);
  missed["imaged"] = false;
  missed["voxels"] = 0;
  missed["mask_volume_cm3"] = 0.0;
  write_json(dir, "scan-under-rib-lesion.json", missed);
  write_json(dir, "rib-error.json",
             {{"boundary_points", nlohmann::json::array()}, {"boundary_point_count", 0}, {"mean_abs_error_m", 0.0012},
              {"max_abs_error_m", 0.002}, {"classified_touches", 20}, {"touches_agreeing_with_truth", 18},
              {"probe_count", 21}, {"provenance", prov("phantom-sim")}});
  io::TriangleMesh mesh;
  for (int i = 0; i <= 60; ++i)
    for (int j = 0; j <= 60; ++j) mesh.vertices.emplace_back(0.005 * i, 0.02 * std::sin(0.1 * i), 0.005 * j);
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      const int a = i * 61 + j;
      mesh.triangles.emplace_back(a, a + 61, a + 1);
      mesh.triangles.emplace_back(a + 1, a + 61, a + 62);
    }
  io::write_mesh_ply((dir / "mesh.ply").string(), mesh, true, true, {"provenance " + prov("cloud2mesh").dump()});
  report::ReportOptions o;
  o.session_dir = dir.string();
  o.max_triangles = 2000;
  const report::Report r = report::build_report(o);
  const auto* f = find(r.json, "force_error_mean_N", "soft-tissue", "y");
  ASSERT_NE(f, nullptr);
  EXPECT_DOUBLE_EQ((*f)["value"].get<double>(), 0.9);
  EXPECT_DOUBLE_EQ((*f)["paper"].get<double>(), 1.22);
  const auto* lv = find(r.json, "lesion_volume_cm3", "soft-tissue");
  ASSERT_NE(lv, nullptr);
  EXPECT_DOUBLE_EQ((*lv)["value"].get<double>(), 6.1);
  EXPECT_DOUBLE_EQ((*lv)["paper"].get<double>(), 6.43);
  // A volume without the lesion has no volume figure (not 0 cm3), and the page says why.
  const auto* missed_lv = find(r.json, "lesion_volume_cm3", "under-rib");
  ASSERT_NE(missed_lv, nullptr);
  EXPECT_TRUE((*missed_lv)["value"].is_null());
  EXPECT_NE((*missed_lv)["note"].get<std::string>().find("not imaged"), std::string::npos);
  EXPECT_EQ(find(r.json, "lesion_mask_volume_cm3", "under-rib"), nullptr);
  EXPECT_NE(r.html.find("Not imaged: the volume holds no ultrasound"), std::string::npos);
  const auto* rb = find(r.json, "rib_boundary_error_mm", "ribs");
  ASSERT_NE(rb, nullptr);
  EXPECT_NEAR((*rb)["value"].get<double>(), 1.2, 1e-12);
  EXPECT_TRUE((*rb)["paper"].is_null());
  // The 3D view's mesh is decimated to the limit and says so.
  EXPECT_LE(r.json["display"]["mesh"]["shown_triangles"].get<int>(), 2000);
  EXPECT_EQ(r.json["display"]["mesh"]["source_triangles"].get<int>(), 7200);
  EXPECT_NE(r.html.find("id=\"view3d\""), std::string::npos);
  EXPECT_NE(r.html.find("decimated for display: "), std::string::npos);
  bool mesh_prov = false;
  for (const auto& in : r.json["inputs"])
    if (in["file"] == "mesh.ply") mesh_prov = in["provenance"].is_object() && in["provenance"]["tool"] == "cloud2mesh";
  EXPECT_TRUE(mesh_prov);
}

TEST(ScanReport, BadInputNamesTheFile) {
  const fs::path root = test::scratch_dir("report");
  EXPECT_THROW(build(root / "no-such-dir"), InputError);
  const fs::path empty = root / "empty";
  fs::create_directories(empty);
  test::write_file(empty, "notes.txt", "nothing of robus");
  try {
    build(empty);
    FAIL() << "an empty directory was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("holds no file of a robus session"), std::string::npos) << e.what();
  }
  const fs::path bad = root / "malformed";
  fs::create_directories(bad);
  write_json(bad, "replay.json", {{"format", "robus-scan-summary"}});  // lacks the required figures
  try {
    build(bad);
    FAIL() << "a malformed summary was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), (bad / "replay.json").string());
  }
  test::write_file(bad, "replay.json", "{ not json");
  EXPECT_THROW(build(bad), InputError);
}

TEST(ScanReport, DecimationKeepsEveryExtreme) {
  std::vector<double> t(600000), v(600000);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (std::size_t i = 0; i < t.size(); ++i) {
    t[i] = 0.001 * static_cast<double>(i);
    v[i] = i < 1000 ? NAN : noise(rng);
  }
  v[123457] = 50.0;   // a spike
  v[400001] = -40.0;  // and a dip
  const auto d = report::decimate_min_max(t, v, 1500);
  EXPECT_LE(d.t.size(), 1500u);
  EXPECT_GT(d.t.size(), 1000u);
  double hi = -1e9, lo = 1e9;
  for (double x : d.v)
    if (std::isfinite(x)) hi = std::max(hi, x), lo = std::min(lo, x);
  EXPECT_EQ(hi, 50.0);
  EXPECT_EQ(lo, -40.0);
  EXPECT_TRUE(std::isnan(d.v.front()));  // the NaN start is a gap
  for (std::size_t i = 1; i < d.t.size(); ++i) EXPECT_LE(d.t[i - 1], d.t[i]);
  // Short series are left alone.
  const auto s = report::decimate_min_max({0, 1, 2}, {3, 4, 5}, 1500);
  EXPECT_EQ(s.v, (std::vector<double>{3, 4, 5}));
  // Ticks are round numbers covering the range.
  EXPECT_EQ(report::nice_ticks(0.0, 10.0, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
}

TEST(ScanReport, PaperValuesAreTheTexts) {
  EXPECT_EQ(report::paper_value("orientation_error_mean_deg", "under-rib", "z"), 1.4);
  EXPECT_EQ(report::paper_value("position_error_mean_m", "soft-tissue", "z"), 0.0108);
  EXPECT_EQ(report::paper_value("force_error_mean_N", "under-rib", "y"), 1.08);
  EXPECT_EQ(report::paper_value("trimmed_distance_m", "freehand", ""), 3.03);
  EXPECT_EQ(report::paper_value("lesion_volume_cm3", "under-rib", ""), 7.11);
  EXPECT_EQ(report::paper_value("replay_dhash_reduction_pct", "sagittal", ""), 66.7);
  EXPECT_FALSE(report::paper_value("rib_boundary_error_mm", "ribs", ""));
  // compare.json (compare-sessions): one reduction per view, the paper's value where it has one.
  const auto views = report::compare_views(
      {{"reductions",
        {{{"label", "pancreas transverse"}, {"reduction_pct", 92.3}, {"paper_pct", 72.7}, {"matching_closer", true}},
         {{"label", "liver sagittal"}, {"reduction_pct", -5.0}, {"paper_pct", 66.7}, {"matching_closer", false}},
         {{"label", "t=3"}, {"reduction_pct", 10.0}, {"paper_pct", nullptr}, {"matching_closer", true}}}}});
  ASSERT_EQ(views.size(), 3u);
  EXPECT_EQ(views[0].paper_pct, 72.7);
  EXPECT_TRUE(views[0].matching_closer);
  EXPECT_EQ(views[1].reduction_pct, -5.0);
  EXPECT_FALSE(views[1].matching_closer);
  EXPECT_FALSE(views[2].paper_pct);
}

// A 10-minute scan at 1 kHz (600k samples per stream): the page stays small and quick to make.
TEST(ScanReport, ATenMinuteScanMakesAPageOfBoundedSize) {
  const fs::path dir = test::scratch_dir("report") / "long";
  fs::create_directories(dir);
  io::write_session((dir / "replay.h5").string(), scan_session(600.0, 1000.0, 6), true);
  write_json(dir, "replay.json", scan_summary({0.1, 0.2, 0.3}));
  const auto t0 = std::chrono::steady_clock::now();
  const report::Report r = build(dir);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("10-minute scan: page %.0f KiB, built in %.2f s\n", r.html.size() / 1024.0, seconds);
  EXPECT_LT(r.html.size(), 2u * 1024 * 1024);
  for (const auto& p : r.json["display"]["plots"]) {
    EXPECT_EQ(p["samples"].get<int>(), 600000) << p["title"];
    EXPECT_LE(p["shown"].get<int>(), 1500) << p["title"];
  }
  EXPECT_NE(r.html.find("decimated for display: "), std::string::npos);
}
