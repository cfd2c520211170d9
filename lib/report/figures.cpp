#include "report/figures.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

namespace robus::report {

namespace {

using Key = std::tuple<std::string, std::string, std::string>;

// The paper's numbers (results section, checked against the text): position in cm and force in N
// per phantom axis x, y, z; stored here in the figure's own unit.
const std::map<Key, double>& paper_table() {
  static const std::map<Key, double> t = [] {
    std::map<Key, double> m;
    auto axes = [&m](const std::string& name, const std::string& subject, double x, double y, double z) {
      m[{name, subject, "x"}] = x;
      m[{name, subject, "y"}] = y;
      m[{name, subject, "z"}] = z;
    };
    // "The average values of the three singular values were ... 13.90 N, 0.12 N, and 0.03 N."
    m[{"sigma_mean_N", "freehand", "sigma1"}] = 13.90;
    m[{"sigma_mean_N", "freehand", "sigma2"}] = 0.12;
    m[{"sigma_mean_N", "freehand", "sigma3"}] = 0.03;
    // "The average ratio between the largest and second-largest ... 217 %, ... smallest ... 721 %."
    m[{"sigma_ratio12_mean", "freehand", ""}] = 2.17;
    m[{"sigma_ratio13_mean", "freehand", ""}] = 7.21;
    // "The full scan was performed in 362 s and the reduced scan time is 172 s, ... 52.5 %";
    // "27.3 m in the freehand scan and 3.03 m in the reduced scan, ... 88.9 %".
    m[{"full_time_s", "freehand", ""}] = 362.0;
    m[{"trimmed_time_s", "freehand", ""}] = 172.0;
    m[{"trim_time_reduction_pct", "freehand", ""}] = 52.5;
    m[{"full_distance_m", "freehand", ""}] = 27.3;
    m[{"trimmed_distance_m", "freehand", ""}] = 3.03;
    m[{"trim_distance_reduction_pct", "freehand", ""}] = 88.9;
    // Replay: 0.70, 0.44, 0.50 cm; 2.4, 1.6, 2.3 deg; 0.20, 0.28, 2.20 N.
    axes("position_error_mean_m", "replay", 0.0070, 0.0044, 0.0050);
    axes("orientation_error_mean_deg", "replay", 2.4, 1.6, 2.3);
    axes("force_error_mean_N", "replay", 0.20, 0.28, 2.20);
    // Rib boundary sweep: 0.62, 0.31, 0.57 cm; 0.8, 1.2, 1.4 deg; 0.16, 1.08, 0.68 N.
    axes("position_error_mean_m", "under-rib", 0.0062, 0.0031, 0.0057);
    axes("orientation_error_mean_deg", "under-rib", 0.8, 1.2, 1.4);
    axes("force_error_mean_N", "under-rib", 0.16, 1.08, 0.68);
    // Soft-tissue sweep: 0.48, 0.27, 1.08 cm; 0.7, 0.4, 0.7 deg; 0.26, 1.22, 0.14 N.
    axes("position_error_mean_m", "soft-tissue", 0.0048, 0.0027, 0.0108);
    axes("orientation_error_mean_deg", "soft-tissue", 0.7, 0.4, 0.7);
    axes("force_error_mean_N", "soft-tissue", 0.26, 1.22, 0.14);
    // "The minimum bounding boxes ... measure 7.11 cm3 and 6.43 cm3"; the lesion's nominal 20 mm.
    m[{"lesion_volume_cm3", "under-rib", ""}] = 7.11;
    m[{"lesion_volume_cm3", "soft-tissue", ""}] = 6.43;
    for (const char* s : {"replay", "under-rib", "soft-tissue"}) {
      m[{"lesion_nominal_volume_cm3", s, ""}] = 8.0;
      m[{"lesion_equivalent_diameter_mm", s, ""}] = 20.0;
    }
    // "72.7 % and 66.7 % less than the distances ... to the opposite robotic images".
    m[{"replay_dhash_reduction_pct", "transverse", ""}] = 72.7;
    m[{"replay_dhash_reduction_pct", "sagittal", ""}] = 66.7;
    return m;
  }();
  return t;
}

const char* const kAxes[3] = {"x", "y", "z"};

class Collector {
 public:
  explicit Collector(std::vector<Figure>& out) : out_(out) {}
  void add(const std::string& name, const std::string& subject, const std::string& component, double value,
           const std::string& unit, const std::string& source, const std::string& note = "") {
    out_.push_back({name, subject, component, value, unit, paper_value(name, subject, component), source, note});
  }
  // A number of `doc` (NaN when absent or not a number).
  static double number(const nlohmann::json& doc, const std::string& key) {
    const auto it = doc.find(key);
    return (it != doc.end() && it->is_number()) ? it->get<double>() : NAN;
  }
  void axes(const nlohmann::json& doc, const std::string& key, const std::string& name, const std::string& subject,
            const std::string& unit, const std::string& source, const std::string& note = "") {
    const auto it = doc.find(key);
    for (int i = 0; i < 3; ++i) {
      const bool ok = it != doc.end() && it->is_array() && it->size() == 3 && (*it)[i].is_number();
      add(name, subject, kAxes[i], ok ? (*it)[i].get<double>() : NAN, unit, source, note);
    }
  }

 private:
  std::vector<Figure>& out_;
};

void pod_figures(const SessionInputs& in, Collector& c) {
  const nlohmann::json* pod = in.doc("pod.json");
  if (!pod) return;
  const auto& s = (*pod)["sigma_mean_N"];
  for (int i = 0; i < 3; ++i)
    c.add("sigma_mean_N", "freehand", "sigma" + std::to_string(i + 1), s[i].get<double>(), "N", "pod.json");
  c.add("sigma_ratio12_mean", "freehand", "", Collector::number(*pod, "ratio12_mean"), "1", "pod.json",
        "mean of sigma1/sigma2; the paper's \"217 %\"");
  c.add("sigma_ratio13_mean", "freehand", "", Collector::number(*pod, "ratio13_mean"), "1", "pod.json",
        "mean of sigma1/sigma3; the paper's \"721 %\"");
}

void trim_figures(const SessionInputs& in, Collector& c) {
  const nlohmann::json* t = in.doc("trim.json");
  if (!t) return;
  c.add("full_time_s", "freehand", "", Collector::number(*t, "full_time_s"), "s", "trim.json");
  c.add("trimmed_time_s", "freehand", "", Collector::number(*t, "trimmed_time_s"), "s", "trim.json");
  c.add("trim_time_reduction_pct", "freehand", "", Collector::number(*t, "time_reduction_pct"), "pct", "trim.json");
  c.add("full_distance_m", "freehand", "", Collector::number(*t, "full_distance_m"), "m", "trim.json");
  c.add("trimmed_distance_m", "freehand", "", Collector::number(*t, "trimmed_distance_m"), "m", "trim.json");
  c.add("trim_distance_reduction_pct", "freehand", "", Collector::number(*t, "distance_reduction_pct"), "pct",
        "trim.json");
}

void tracking_figures(const SessionInputs& in, Collector& c) {
  for (const Sweep& sw : sweeps()) {
    const nlohmann::json* s = in.doc(sw.summary);
    if (!s) continue;
    c.axes(*s, "position_error_mean_m", "position_error_mean_m", sw.subject, "m", sw.summary);
    c.axes(*s, "orientation_error_mean_deg", "orientation_error_mean_deg", sw.subject, "deg", sw.summary);
    c.axes(*s, "force_error_mean_N", "force_error_mean_N", sw.subject, "N", sw.summary,
           "force space, against the controller's desired force (after modulation)");
    c.axes(*s, "force_error_nominal_mean_N", "force_error_nominal_mean_N", sw.subject, "N", sw.summary,
           sw.subject == "replay" ? "force space, against the expert's recorded force (capped)"
                                  : "force space, against the path's nominal force (capped)");
    c.add("peak_force_N", sw.subject, "", Collector::number(*s, "peak_force_N"), "N", sw.summary);
    c.add("follow_duration_s", sw.subject, "", Collector::number(*s, "follow_duration_s"), "s", sw.summary);
  }
}

void rib_figures(const SessionInputs& in, Collector& c) {
  if (const nlohmann::json* e = in.doc("rib-error.json")) {
    c.add("rib_boundary_error_mm", "ribs", "", 1000.0 * Collector::number(*e, "mean_abs_error_m"), "mm",
          "rib-error.json", "mean absolute distance of the boundary points to the true costal margin");
    c.add("rib_boundary_error_max_mm", "ribs", "", 1000.0 * Collector::number(*e, "max_abs_error_m"), "mm",
          "rib-error.json");
  }
  if (const nlohmann::json* r = in.doc("ribs.json")) {
    c.add("rib_touches", "ribs", "", Collector::number(*r, "probe_count"), "1", "ribs.json");
    c.add("rib_probing_time_s", "ribs", "", Collector::number(*r, "probing_time_s"), "s", "ribs.json");
  }
  for (const char* sweep : {"under-rib", "soft-tissue"}) {
    const std::string file = std::string("shadow-") + sweep + ".json";
    if (const nlohmann::json* s = in.doc(file))
      c.add("shadow_fraction_pct", sweep, "", 100.0 * Collector::number(*s, "shadow_fraction"), "pct", file);
  }
  if (const nlohmann::json* r = in.doc("soft-tissue-clearance.json"))
    c.add("rib_clearance_min_face_mm", "soft-tissue", "", 1000.0 * Collector::number(*r, "min_face_m"), "mm",
          "soft-tissue-clearance.json", "signed distance of the probe faces to the true boundary (negative inside)");
}

// The autonomous session's eyes: the stereo rig's calibration, cloud, hand-eye and registration
// against the rig's truth, and the mesh against the true skin (phantom only).
void vision_figures(const SessionInputs& in, Collector& c) {
  if (const nlohmann::json* k = in.doc("stereo/calibration.json")) {
    c.add("stereo_rms_reprojection_px", "vision", "", Collector::number(*k, "rms_reprojection_px"), "px",
          "stereo/calibration.json");
    c.add("stereo_baseline_m", "vision", "", Collector::number(*k, "baseline_m"), "m", "stereo/calibration.json");
  }
  if (const nlohmann::json* e = in.doc("stereo/stereo-error.json")) {
    c.add("stereo_cloud_error_mean_mm", "vision", "", 1000.0 * Collector::number(*e, "mean_abs_error_m"), "mm",
          "stereo/stereo-error.json", "range along each ray against the true skin (camera frame)");
    c.add("stereo_cloud_error_p95_mm", "vision", "", 1000.0 * Collector::number(*e, "p95_abs_error_m"), "mm",
          "stereo/stereo-error.json");
  }
  const auto truth_error = [&](const char* file, const char* what) {
    const nlohmann::json* d = in.doc(file);
    if (!d || !d->contains("truth_error") || !(*d)["truth_error"].is_object()) return;
    const nlohmann::json& t = (*d)["truth_error"];
    c.add(std::string(what) + "_error_mm", "vision", "", 1000.0 * Collector::number(t, "translation_m"), "mm", file,
          "against the rig's truth");
    c.add(std::string(what) + "_error_deg", "vision", "", Collector::number(t, "rotation_deg"), "deg", file);
  };
  truth_error("stereo/hand-eye.json", "hand_eye");
  truth_error("stereo/registration.json", "registration");
  if (const nlohmann::json* m = in.doc("mesh-error.json")) {
    c.add("mesh_skin_error_mean_mm", "vision", "", 1000.0 * Collector::number(*m, "mean_abs_error_m"), "mm",
          "mesh-error.json", "mesh vertices on the supported skin to the true skin");
    c.add("mesh_skin_error_p95_mm", "vision", "", 1000.0 * Collector::number(*m, "p95_abs_error_m"), "mm",
          "mesh-error.json");
  }
}

void lesion_figures(const SessionInputs& in, Collector& c) {
  for (const Volume& v : volumes()) {
    const nlohmann::json* l = in.doc(v.report);
    if (!l) continue;
    if (!l->value("imaged", true)) {  // segment-lesion --not-imaged-ok: no ultrasound at the seed
      c.add("lesion_volume_cm3", v.subject, "", NAN, "cm3", v.report,
            "not imaged: the volume holds no ultrasound at the lesion's seed (the sweep missed it)");
      continue;
    }
    c.add("lesion_volume_cm3", v.subject, "", Collector::number(*l, "bbox_volume_cm3"), "cm3", v.report,
          "minimum bounding box of the segmented lesion (the paper's measure)");
    c.add("lesion_mask_volume_cm3", v.subject, "", Collector::number(*l, "mask_volume_cm3"), "cm3", v.report);
    c.add("lesion_nominal_volume_cm3", v.subject, "", Collector::number(*l, "bbox_volume_cm3"), "cm3", v.report,
          "the bounding box against the paper's nominal 8 cm3 of the 20 mm lesion");
    c.add("lesion_equivalent_diameter_mm", v.subject, "", Collector::number(*l, "equivalent_diameter_mm"), "mm",
          v.report, "against the manufacturer's 20 mm");
  }
}

void dhash_figures(const SessionInputs& in, Collector& c) {
  const nlohmann::json* cmp = in.doc("compare.json");
  if (!cmp) return;
  for (const CompareView& v : compare_views(*cmp)) c.add("replay_dhash_reduction_pct", v.label, "", v.reduction_pct,
                                                         "pct", "compare.json");
}

}  // namespace

nlohmann::json figure_json(const Figure& f) {
  nlohmann::json j = {{"name", f.name},
                      {"subject", f.subject},
                      {"component", f.component.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.component)},
                      {"value", std::isfinite(f.value) ? nlohmann::json(f.value) : nlohmann::json(nullptr)},
                      {"unit", f.unit},
                      {"paper", f.paper ? nlohmann::json(*f.paper) : nlohmann::json(nullptr)},
                      {"source", f.source}};
  if (!f.note.empty()) j["note"] = f.note;
  return j;
}

std::optional<double> paper_value(const std::string& name, const std::string& subject, const std::string& component) {
  const auto& t = paper_table();
  const auto it = t.find({name, subject, component});
  if (it == t.end()) return std::nullopt;
  return it->second;
}

std::vector<CompareView> compare_views(const nlohmann::json& cmp) {
  // compare-sessions' document (schemas/compare-sessions.schema.json, validated on reading):
  // one entry of `reductions` per view, with the paper's value where the view is the paper's.
  std::vector<CompareView> out;
  const auto reductions = cmp.find("reductions");
  if (reductions == cmp.end() || !reductions->is_array()) return out;
  for (const auto& r : *reductions) {
    CompareView cv;
    cv.label = r.value("label", std::string("view ") + std::to_string(out.size() + 1));
    cv.reduction_pct = r.value("reduction_pct", NAN);
    const auto paper = r.find("paper_pct");
    if (paper != r.end() && paper->is_number()) cv.paper_pct = paper->get<double>();
    cv.matching_closer = r.value("matching_closer", false);
    out.push_back(cv);
  }
  return out;
}

std::vector<Figure> extract_figures(const SessionInputs& in) {
  std::vector<Figure> figures;
  Collector c(figures);
  pod_figures(in, c);
  trim_figures(in, c);
  tracking_figures(in, c);
  vision_figures(in, c);
  rib_figures(in, c);
  lesion_figures(in, c);
  dhash_figures(in, c);
  // Grouped by what they are of, in the page's order (stable: the order inside a group stays).
  auto rank = [](const std::string& subject) {
    static const char* const order[] = {"freehand", "replay", "vision", "ribs", "under-rib", "soft-tissue"};
    for (int i = 0; i < 6; ++i)
      if (subject == order[i]) return i;
    return 6;
  };
  std::stable_sort(figures.begin(), figures.end(),
                   [&](const Figure& a, const Figure& b) { return rank(a.subject) < rank(b.subject); });
  // dHash views carry the paper's value in compare.json (or by plane): put it on the figure.
  if (const nlohmann::json* cmp = in.doc("compare.json")) {
    const auto views = compare_views(*cmp);
    std::size_t k = 0;
    for (auto& f : figures)
      if (f.name == "replay_dhash_reduction_pct" && k < views.size()) f.paper = views[k++].paper_pct;
  }
  return figures;
}

const std::vector<Sweep>& sweeps() {
  static const std::vector<Sweep> s = {
      {"replay", "replay.json", "replay.h5", "Robotic replay of the trimmed freehand exam"},
      {"under-rib", "scan-under-rib.json", "scan-under-rib.h5", "Autonomous rib boundary sweep"},
      {"soft-tissue", "scan-soft-tissue.json", "scan-soft-tissue.h5", "Autonomous soft-tissue sweep"}};
  return s;
}

const std::vector<Volume>& volumes() {
  static const std::vector<Volume> v = {
      {"replay", "replay-lesion.json", "replay-lesion.png", "Replay volume"},
      {"under-rib", "scan-under-rib-lesion.json", "scan-under-rib-lesion.png", "Rib boundary sweep volume"},
      {"soft-tissue", "scan-soft-tissue-lesion.json", "scan-soft-tissue-lesion.png", "Soft-tissue sweep volume"}};
  return v;
}

}  // namespace robus::report
