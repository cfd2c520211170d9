#include "report/page_sections.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/errors.h"
#include "core/whole_file.h"
#include "report/mesh_view.h"
#include "report/plots.h"
#include "report/svg_chart.h"

namespace robus::report {

namespace {

std::string fmt(double x, int decimals) {
  if (!std::isfinite(x)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, x);
  return buf;
}

std::string code(const std::string& s) { return "<code>" + escape_html(s) + "</code>"; }

std::string open_section(const std::string& id, const std::string& title, const std::string& lead) {
  std::string s = "<section class=\"rs\" id=\"" + id + "\"><h2>" + escape_html(title) + "</h2>";
  if (!lead.empty()) s += "<p class=\"lead\">" + lead + "</p>";
  return s;
}

// The "missing" box of the files among `names` that the session lacks (one box, a line per file).
std::string missing_box(const SessionInventory& inv, const std::vector<std::string>& names) {
  const auto missing = inv.missing_of(names);
  if (missing.empty()) return "";
  std::string s = "<div class=\"missing\"><b>missing:</b><ul>";
  for (const MissingFile& m : missing) {
    s += "<li>" + code(m.file.name) + " &mdash; " + escape_html(m.file.stage) + "; made by " + code(m.file.made_by) +
         ": " + code(m.make_command);
    if (m.file.phantom_only) s += " (phantom sessions only)";
    s += "</li>";
  }
  return s + "</ul></div>";
}

// The box for a section whose whole experiment is not in this directory.
std::string absent_experiment_box(const std::string& experiment, const std::string& what) {
  return "<div class=\"missing\"><b>not in this session:</b> " + escape_html(what) + " (part of the " + experiment +
         " experiment, whose session directory is another one: " + code("make -f Makefile.pipeline " + experiment) +
         ", docs/sessions.md).</div>";
}

std::string decimation_note(const Plot& p) {
  if (p.samples == 0) return "";
  if (p.shown >= p.samples)
    return "<p class=\"note\">" + std::to_string(p.samples) + " samples per series, all drawn.</p>";
  return "<p class=\"note\">decimated for display: " + std::to_string(p.shown) + " of " + std::to_string(p.samples) +
         " samples per series (minimum and maximum of each time bucket, so that peaks stay visible).</p>";
}

std::string chart_html(PageContext& c, const std::string& section, const Plot& p) {
  nlohmann::json j = plot_json(p);
  j["section"] = section;
  c.display["plots"].push_back(j);
  return render_svg(p.chart) + decimation_note(p) +
         (p.note.empty() ? "" : "<p class=\"note\">" + escape_html(p.note) + "</p>");
}

const Figure* find_figure(const std::vector<Figure>& figs, const std::string& name, const std::string& subject,
                          const std::string& component) {
  for (const auto& f : figs)
    if (f.name == name && f.subject == subject && f.component == component) return &f;
  return nullptr;
}

std::string value_cell(const Figure& f) {
  const DisplayValue d = display_of(f);
  return fmt(f.value * d.factor, d.decimals);
}

std::string paper_cell(const Figure& f) {
  if (!f.paper) return "&mdash;";
  const DisplayValue d = display_of(f);
  return fmt(*f.paper * d.factor, d.decimals);
}

std::string deviation_cell(const Figure& f) {
  if (!f.paper || !std::isfinite(f.value) || *f.paper == 0.0) return "";
  const double r = f.value / *f.paper;
  return "&times;" + fmt(r, 2);
}

// A small table of the three-axis means of a sweep beside the paper's.
std::string axis_table(const std::vector<Figure>& figs, const std::string& subject) {
  struct Row {
    const char* name;
    const char* label;
  };
  const Row rows[] = {{"position_error_mean_m", "mean |position error| (cm)"},
                      {"orientation_error_mean_deg", "mean |orientation error| (deg)"},
                      {"force_error_mean_N", "mean |force error| (N)"}};
  std::string s = "<table><tr><th></th><th>x</th><th>y</th><th>z</th><th>paper x</th><th>paper y</th><th>paper z</th></tr>";
  for (const Row& r : rows) {
    s += "<tr><td>" + std::string(r.label) + "</td>";
    std::string paper;
    for (const char* a : {"x", "y", "z"}) {
      const Figure* f = find_figure(figs, r.name, subject, a);
      s += "<td class=\"num\">" + (f ? value_cell(*f) : std::string("n/a")) + "</td>";
      paper += "<td class=\"num\">" + (f ? paper_cell(*f) : std::string("&mdash;")) + "</td>";
    }
    s += paper + "</tr>";
  }
  return s + "</table>";
}

std::string subject_title(const std::string& subject) {
  if (subject == "freehand") return "Freehand exam: POD of the contact forces, trim to a survey reference";
  if (subject == "replay") return "Robotic replay of the trimmed exam";
  if (subject == "vision") return "From stereo images to the patient's surface (against the rig's truth)";
  if (subject == "ribs") return "Rib delineation by touch";
  if (subject == "under-rib") return "Autonomous rib boundary sweep (under-rib)";
  if (subject == "soft-tissue") return "Autonomous soft-tissue sweep";
  return "dHash comparison: " + escape_html(subject);
}

bool experiment_present(const SessionInventory& inv, const std::string& experiment) {
  return experiment == "replay" ? inv.replay : inv.autonomous;
}

std::string experiment_of(const Sweep& sw) { return sw.subject == "replay" ? "replay" : "autonomous"; }

}  // namespace

const io::Session& PageContext::session(const std::string& name) {
  auto it = sessions.find(name);
  if (it != sessions.end()) return it->second;
  io::SessionRequirements req;
  req.skip_pixels = true;
  return sessions.emplace(name, io::read_session(in.inventory.path(name), req)).first->second;
}

std::string base64(const std::string& bytes) {
  static const char* const a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += a[(v >> 18) & 63];
    out += a[(v >> 12) & 63];
    out += a[(v >> 6) & 63];
    out += a[v & 63];
  }
  if (i < bytes.size()) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += a[(v >> 18) & 63];
    out += a[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? a[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string png_img(const std::string& path, const std::string& alt, const std::string& css_class) {
  const std::string bytes = read_whole_file(path);
  if (bytes.size() < 8 || bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) throw InputError(path, "is not a PNG file");
  return "<img" + (css_class.empty() ? std::string() : " class=\"" + css_class + "\"") + " alt=\"" +
         escape_html(alt) + "\" src=\"data:image/png;base64," + base64(bytes) + "\">";
}

DisplayValue display_of(const Figure& f) {
  if (f.name == "position_error_mean_m") return {100.0, "cm", 2};
  if (f.unit == "deg") return {1.0, "deg", 1};
  if (f.unit == "pct") return {1.0, "%", 1};
  if (f.unit == "s") return {1.0, "s", 1};
  if (f.unit == "1") return {1.0, "", f.name.find("ratio") != std::string::npos ? 2 : 0};
  return {1.0, f.unit == "cm3" ? "cm&sup3;" : f.unit, 2};
}

std::string section_figures(PageContext& c) {
  std::string s = open_section("figures", "Figures beside the paper's",
                               "Every figure of this session; the paper's value (Piedra, Jeffrey, Khatib, "
                               "results section) where it gives one, in the paper's unit; ratio = this session / "
                               "paper. Per-axis figures are x / y / z of the phantom frame. The same numbers, in SI "
                               "units, are in report.json.");
  if (c.figures.empty()) return s + "<div class=\"missing\"><b>missing:</b> no figure files in this session.</div></section>";
  s += "<table><tr><th>figure</th><th>this session</th><th>paper</th><th>unit</th><th>ratio</th><th>source</th></tr>";
  std::string subject;
  const auto& figs = c.figures;
  for (std::size_t i = 0; i < figs.size();) {
    const Figure& f = figs[i];
    if (f.subject != subject) {
      subject = f.subject;
      s += "<tr class=\"grp\"><td colspan=\"6\">" + subject_title(subject) + "</td></tr>";
    }
    // x, y, z of one figure in one row.
    std::size_t n = 1;
    if (f.component == "x" && i + 2 < figs.size() && figs[i + 1].name == f.name && figs[i + 2].name == f.name &&
        figs[i + 1].subject == f.subject && figs[i + 2].subject == f.subject)
      n = 3;
    std::string value, paper, ratio;
    for (std::size_t k = i; k < i + n; ++k) {
      const std::string sep = k == i ? "" : " / ";
      value += sep + value_cell(figs[k]);
      paper += sep + paper_cell(figs[k]);
      const std::string r = deviation_cell(figs[k]);
      ratio += sep + (r.empty() ? std::string("&mdash;") : r);
    }
    if (!f.paper) ratio = "";
    std::string label = f.name;
    if (n == 1 && !f.component.empty()) label += " (" + f.component + ")";
    s += "<tr><td title=\"" + escape_html(f.note) + "\">" + escape_html(label) + "</td><td class=\"num\">" + value +
         "</td><td class=\"num\">" + paper + "</td><td>" + display_of(f).unit + "</td><td class=\"dev\">" + ratio +
         "</td><td class=\"src\">" + escape_html(f.source) + (f.note.empty() ? "" : " &middot; " + escape_html(f.note)) +
         "</td></tr>";
    i += n;
  }
  return s + "</table></section>";
}

std::string section_pod(PageContext& c) {
  const auto& inv = c.in.inventory;
  std::string s = open_section("pod", "Contact-force direction (POD of the expert's forces)",
                               "The singular values of the snapshot matrix of the last n contact forces, per force "
                               "sample of the freehand exam: one dominant value means the expert pushes along one "
                               "direction.");
  if (!inv.replay) return s + absent_experiment_box("replay", "the freehand exam and its POD") + "</section>";
  if (inv.has("pod.h5")) s += chart_html(c, "pod", pod_plot(inv.path("pod.h5"), c.options.max_points));
  if (const nlohmann::json* pod = c.in.doc("pod.json")) {
    const auto& m = (*pod)["sigma_mean_N"];
    s += "<p>Mean singular values " + fmt(m[0].get<double>(), 2) + ", " + fmt(m[1].get<double>(), 3) + ", " +
         fmt(m[2].get<double>(), 3) + " N (paper 13.90, 0.12, 0.03 N) over " +
         std::to_string((*pod)["samples"].get<long long>()) + " samples, window " +
         std::to_string((*pod)["window"].get<long long>()) + ".</p>";
  }
  return s + missing_box(inv, {"pod.h5", "pod.json"}) + "</section>";
}

std::string section_tracking(PageContext& c) {
  const auto& inv = c.in.inventory;
  std::string s = open_section(
      "tracking", "Projected motion and force tracking errors",
      "Signed errors per phantom axis (x right, y anterior, z head) during the follow phase, projected into the "
      "motion space (position, orientation) and the force space (force, against the controller's desired force), "
      "as recorded by execute-scan; the summary's means are the means of their absolute values.");
  for (const Sweep& sw : sweeps()) {
    if (!experiment_present(inv, experiment_of(sw))) continue;
    s += "<div class=\"sweep\"><h3>" + escape_html(sw.title) + "</h3>";
    if (sw.subject == "replay")
      s += "<p class=\"note\">The paper's replay errors are of the pancreas transverse portion; these are of the "
           "whole trimmed reference.</p>";
    if (c.in.doc(sw.summary)) s += axis_table(c.figures, sw.subject);
    if (inv.has(sw.scan)) {
      std::string why;
      const auto plots = tracking_plots(c.session(sw.scan), c.options.max_points, &why);
      for (const auto& p : plots) s += chart_html(c, "tracking", p);
      if (plots.empty()) s += "<div class=\"missing\"><b>missing:</b> " + code(sw.scan) + ": " + escape_html(why) + "</div>";
    }
    s += missing_box(inv, {sw.summary, sw.scan}) + "</div>";
  }
  if (!inv.replay) s += absent_experiment_box("replay", "the robotic replay");
  if (!inv.autonomous) s += absent_experiment_box("autonomous", "the rib boundary and soft-tissue sweeps");
  return s + "</section>";
}

std::string section_forces(PageContext& c) {
  const auto& inv = c.in.inventory;
  std::string s = open_section("forces", "Force profiles",
                               "The magnitude of the contact force on the tissue over time: the expert's exam, and "
                               "for every robot scan the sensed force beside the controller's desired force.");
  if (inv.replay) {
    s += "<div class=\"sweep\"><h3>Freehand exam and its replay</h3>";
    if (inv.has("freehand.h5"))
      s += chart_html(c, "forces", exam_force_plot(c.session("freehand.h5"), "The expert's freehand exam (full)",
                                                   c.options.max_points));
    if (inv.has("trimmed.h5"))
      s += chart_html(c, "forces", exam_force_plot(c.session("trimmed.h5"), "The trimmed survey reference",
                                                   c.options.max_points));
    if (inv.has("replay.h5"))
      s += chart_html(c, "forces", scan_force_plot(c.session("replay.h5"), "The robot's replay", c.options.max_points));
    s += missing_box(inv, {"freehand.h5", "trimmed.h5", "replay.h5"}) + "</div>";
  } else {
    s += absent_experiment_box("replay", "the expert's exam and its replay");
  }
  if (inv.autonomous) {
    for (const Sweep& sw : sweeps()) {
      if (sw.subject == "replay") continue;
      s += "<div class=\"sweep\"><h3>" + escape_html(sw.title) + "</h3>";
      if (inv.has(sw.scan))
        s += chart_html(c, "forces", scan_force_plot(c.session(sw.scan), sw.title, c.options.max_points));
      s += missing_box(inv, {sw.scan}) + "</div>";
    }
  } else {
    s += absent_experiment_box("autonomous", "the autonomous sweeps");
  }
  return s + "</section>";
}

std::string section_ribs(PageContext& c) {
  const auto& inv = c.in.inventory;
  std::string s = open_section("ribs", "Rib boundary by touch",
                               "The stiffness of every touch along the sagittal sweep's lateral paths and the rib "
                               "boundary found from them (probe-ribs).");
  if (!inv.autonomous) return s + absent_experiment_box("autonomous", "the rib delineation") + "</section>";
  std::string kv;
  auto add = [&kv](const std::string& k, const std::string& v) { kv += "<div>" + k + "</div><div>" + v + "</div>"; };
  if (const nlohmann::json* r = c.in.doc("ribs.json")) {
    add("strategy", escape_html(r->value("strategy", std::string("?"))));
    add("touches", std::to_string(r->value("probe_count", 0)) + " (" + std::to_string(r->value("failed_count", 0)) +
                       " failed)");
    add("probing time", fmt(r->value("probing_time_s", NAN), 1) + " s");
    add("stiffness rib / soft", fmt(r->value("k_rib_N_per_m", NAN), 0) + " / " + fmt(r->value("k_soft_N_per_m", NAN), 0) +
                                    " N/m");
  }
  if (const nlohmann::json* e = c.in.doc("rib-error.json"))
    add("boundary error (truth)", "mean " + fmt(1000.0 * e->value("mean_abs_error_m", NAN), 2) + " mm, max " +
                                      fmt(1000.0 * e->value("max_abs_error_m", NAN), 2) + " mm over " +
                                      std::to_string(e->value("boundary_point_count", 0)) +
                                      " boundary points (the paper gives no number)");
  s += "<div class=\"side\">";
  if (inv.has("ribs.png")) s += png_img(inv.path("ribs.png"), "stiffness map with the rib boundary");
  if (!kv.empty()) s += "<div class=\"kv\">" + kv + "</div>";
  s += "</div>";
  return s + missing_box(inv, {"ribs.png", "ribs.json", "rib-error.json"}) + "</section>";
}

std::string section_mesh3d(PageContext& c) {
  const auto& inv = c.in.inventory;
  std::string s = open_section("mesh3d", "Patient mesh and planned sweeps",
                               "The surface meshed from the stereo cloud with the planned sweeps on it. Drag to "
                               "rotate, wheel to zoom, double click to reset.");
  if (!inv.autonomous) return s + absent_experiment_box("autonomous", "the patient mesh") + "</section>";
  if (!c.in.mesh) return s + missing_box(inv, {"mesh.ply"}) + "</section>";
  const DecimatedMesh d = decimate_mesh(*c.in.mesh, c.options.max_triangles);
  std::vector<ViewPolyline> lines;
  const struct {
    const char* file;
    const char* label;
    const char* color;
  } paths[] = {{"sagittal.json", "sagittal sweep (touched)", "#7f7f7f"},
               {"under-rib.json", "rib boundary sweep", "#d62728"},
               {"soft-tissue.json", "soft-tissue sweep", "#1f77b4"}};
  for (const auto& p : paths)
    if (const nlohmann::json* doc = c.in.doc(p.file)) lines.push_back({p.label, p.color, path_points(*doc, 3000), false});
  if (const nlohmann::json* r = c.in.doc("ribs.json")) {
    ViewPolyline b{"rib boundary points", "#2ca02c", {}, true};
    const auto& bd = (*r)["boundary"];
    for (const char* side : {"left", "right"})
      if (bd.contains(side))
        for (const auto& p : bd[side]) b.points.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    if (bd.contains("start_m") && bd["start_m"].is_array())
      b.points.emplace_back(bd["start_m"][0].get<double>(), bd["start_m"][1].get<double>(), bd["start_m"][2].get<double>());
    if (!b.points.empty()) lines.push_back(b);
  }
  c.display["mesh"] = {{"source_triangles", d.source_triangles},
                       {"shown_triangles", d.mesh.triangles.size()},
                       {"cluster_cell_m", d.cell_m}};
  std::string json = view_json(d.mesh, lines).dump();
  // Inside <script>, "</" must not appear.
  for (std::size_t k = json.find("</"); k != std::string::npos; k = json.find("</", k)) json.replace(k, 2, "<\\/");
  s += "<div class=\"viewwrap\"><canvas id=\"view3d\" width=\"820\" height=\"560\"></canvas><div class=\"legend3d\">";
  s += "<div><span class=\"sw\" style=\"background:#e8bea0\"></span>mesh</div>";
  for (const auto& l : lines)
    s += "<div><span class=\"sw\" style=\"background:" + l.color + "\"></span>" + escape_html(l.label) + "</div>";
  s += "<p class=\"note\">";
  if (d.cell_m > 0)
    s += "decimated for display: " + std::to_string(d.mesh.triangles.size()) + " of " +
         std::to_string(d.source_triangles) + " triangles (vertex clustering, " + fmt(1000.0 * d.cell_m, 1) +
         " mm cells).";
  else
    s += std::to_string(d.source_triangles) + " triangles, all drawn.";
  s += " Phantom frame: x patient right, y anterior, z head; seen from the front.</p></div></div>";
  s += "<script type=\"application/json\" id=\"mesh-data\">" + json + "</script>";
  return s + missing_box(inv, {"sagittal.json", "under-rib.json", "soft-tissue.json"}) + "</section>";
}

std::string section_volumes(PageContext& c) {
  const auto& inv = c.in.inventory;
  std::string s = open_section("volumes", "Volumes and the hepatic lesion",
                               "Three-plane (MPR) slices of each compounded volume through the segmented lesion, "
                               "with its contour (segment-lesion), and its measures against the paper's.");
  std::string body;
  for (const Volume& v : volumes()) {
    const std::string experiment = v.subject == "replay" ? "replay" : "autonomous";
    if (!experiment_present(inv, experiment)) continue;
    body += "<div class=\"sweep\"><h3>" + escape_html(v.title) + "</h3>";
    body += "<div class=\"side\">";
    if (inv.has(v.picture)) body += png_img(inv.path(v.picture), v.title + ": MPR slices with the lesion contour");
    const nlohmann::json* lesion = c.in.doc(v.report);
    if (lesion && !lesion->value("imaged", true)) {
      body += "<p class=\"note\">Not imaged: the volume holds no ultrasound at the lesion's seed, so this sweep did "
              "not see the lesion (segment-lesion --not-imaged-ok); the slices show the volume at the seed.</p>";
    } else if (lesion) {
      body += "<table><tr><th>measure</th><th>this volume</th><th>paper</th></tr>";
      for (const char* name : {"lesion_volume_cm3", "lesion_mask_volume_cm3", "lesion_equivalent_diameter_mm"}) {
        const Figure* f = find_figure(c.figures, name, v.subject, "");
        if (!f) continue;
        std::string paper = paper_cell(*f);
        if (std::string(name) == "lesion_volume_cm3" && !f->paper) paper = "8 (nominal)";
        body += "<tr><td title=\"" + escape_html(f->note) + "\">" + escape_html(name) + "</td><td class=\"num\">" +
                value_cell(*f) + "</td><td class=\"num\">" + paper + "</td></tr>";
      }
      body += "</table>";
    }
    body += "</div>" + missing_box(inv, {v.report, v.picture}) + "</div>";
  }
  if (!inv.replay) body += absent_experiment_box("replay", "the replay's volume");
  if (!inv.autonomous) body += absent_experiment_box("autonomous", "the sweeps' volumes");
  return s + body + "</section>";
}

std::string section_dhash(PageContext& c) {
  const auto& inv = c.in.inventory;
  std::string s = open_section("dhash", "Freehand against robotic images (dHash)",
                               "Hamming distances of distance-based image hashes between the freehand and the "
                               "replay's images at the most similar poses, normalised by the distance of the two "
                               "freehand images (compare-sessions).");
  if (!inv.replay) return s + absent_experiment_box("replay", "the image comparison") + "</section>";
  if (inv.has("compare.png")) s += png_img(inv.path("compare.png"), "dHash comparison", "wide");
  if (const nlohmann::json* cmp = c.in.doc("compare.json")) {
    const auto views = compare_views(*cmp);
    if (views.empty()) {
      s += "<p class=\"note\">compare.json has no reductions.</p>";
    } else {
      s += "<table><tr><th>view</th><th>matching image closer</th><th>reduction of the distance (%)</th>"
           "<th>paper (%)</th></tr>";
      for (const auto& v : views)
        s += "<tr><td>" + escape_html(v.label) + "</td><td>" + (v.matching_closer ? "yes" : "<b>no</b>") +
             "</td><td class=\"num\">" + fmt(v.reduction_pct, 1) + "</td><td class=\"num\">" +
             (v.paper_pct ? fmt(*v.paper_pct, 1) : std::string("&mdash;")) + "</td></tr>";
      s += "</table>";
    }
  }
  return s + missing_box(inv, {"compare.json", "compare.png"}) + "</section>";
}

std::string section_provenance(PageContext& c, const nlohmann::json& report_provenance) {
  std::string s = open_section("provenance", "Provenance",
                               "Which tool made every file of the session, with which command and when.");
  s += "<div class=\"kv prov\"><div>this report</div><div>" + code(report_provenance.value("command_line", "")) +
       " &middot; " + escape_html(report_provenance.value("tool", "")) + " " +
       escape_html(report_provenance.value("version", "")) + " &middot; " +
       escape_html(report_provenance.value("created_utc", "")) + "</div><div>session directory</div><div>" +
       code(c.in.inventory.dir) + "</div></div>";
  s += "<table class=\"prov\" style=\"margin-top:8px\"><tr><th>file</th><th>tool</th><th>version</th><th>created (UTC)</th>"
       "<th>command line</th></tr>";
  for (const auto& e : c.in.provenance) {
    const nlohmann::json& p = e["provenance"];
    s += "<tr><td>" + code(e["file"].get<std::string>()) + "</td>";
    if (p.is_object())
      s += "<td>" + escape_html(p.value("tool", "")) + "</td><td>" + escape_html(p.value("version", "")) + "</td><td>" +
           escape_html(p.value("created_utc", "")) + "</td><td>" + code(p.value("command_line", "")) + "</td>";
    else
      s += "<td colspan=\"4\" class=\"src\">no provenance in the file (a picture)</td>";
    s += "</tr>";
  }
  return s + "</table></section>";
}

std::string section_missing(PageContext& c) {
  const auto& inv = c.in.inventory;
  std::string s = open_section("missing", "Missing files",
                               "Files of the session layout (docs/sessions.md) that this directory lacks, and how to "
                               "make them.");
  if (inv.missing.empty()) s += "<p>None: every file of the session's experiments is there.</p>";
  std::vector<std::string> all;
  for (const auto& m : inv.missing) all.push_back(m.file.name);
  s += missing_box(inv, all);
  if (!inv.replay) s += absent_experiment_box("replay", "the freehand exam, its POD, trim, replay and comparison");
  if (!inv.autonomous) s += absent_experiment_box("autonomous", "the mesh, the ribs and the two autonomous sweeps");
  return s + "</section>";
}

}  // namespace robus::report
