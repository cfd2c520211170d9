#include "report/scan_report.h"

#include <chrono>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "report/figures.h"
#include "report/page_sections.h"
#include "report/session_inputs.h"
#include "report/svg_chart.h"

namespace robus::detail {
const char* report_page_js();
const char* report_page_css();
}  // namespace robus::detail

namespace robus::report {

namespace {

nlohmann::json missing_json(const std::vector<MissingFile>& missing) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& m : missing)
    a.push_back({{"file", m.file.name},
                 {"experiment", m.file.experiment},
                 {"stage", m.file.stage},
                 {"made_by", m.file.made_by},
                 {"make_command", m.make_command},
                 {"phantom_only", m.file.phantom_only}});
  return a;
}

std::string page_header(const SessionInventory& inv, const nlohmann::json& provenance) {
  std::string experiments;
  if (inv.replay) experiments += "<span class=\"chip\">replay experiment</span>";
  if (inv.autonomous) experiments += "<span class=\"chip\">autonomous experiment</span>";
  experiments += "<span class=\"chip\">" + std::to_string(inv.present.size()) + " files</span>";
  if (!inv.missing.empty())
    experiments += "<a href=\"#missing\"><span class=\"chip warn\">" + std::to_string(inv.missing.size()) +
                   " missing</span></a>";
  std::string s = "<header class=\"top\"><h1>robus scan report</h1><div class=\"sub\">" + escape_html(inv.dir) +
                  " &middot; made " + escape_html(provenance.value("created_utc", "")) + " by scan-report " +
                  escape_html(provenance.value("version", "")) +
                  " &middot; reproducing Piedra, Jeffrey, Khatib, <i>Visuotactile and Explicitly Force-Controlled "
                  "Robotic Ultrasound for Abdominal Volumetric Reconstruction</i></div><div class=\"chips\">" +
                  experiments + "</div></header>";
  s += "<nav class=\"toc\">";
  const char* titles[] = {"Figures", "POD",  "Tracking", "Forces",     "Ribs",
                          "3D view", "Volumes", "dHash", "Provenance", "Missing"};
  const auto& ids = section_ids();
  for (std::size_t i = 0; i < ids.size(); ++i) s += "<a href=\"#" + ids[i] + "\">" + titles[i] + "</a>";
  return s + "</nav>";
}

}  // namespace

const std::vector<std::string>& section_ids() {
  static const std::vector<std::string> ids = {"figures", "pod",     "tracking", "forces",     "ribs",
                                               "mesh3d",  "volumes", "dhash",    "provenance", "missing"};
  return ids;
}

Report build_report(const ReportOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const SessionInventory inv = take_inventory(options.session_dir);
  const SessionInputs in = read_inputs(inv);
  const std::vector<Figure> figures = extract_figures(in);
  const nlohmann::json provenance = robus::provenance().to_json();

  PageContext c{in, options, figures, {{"plots", nlohmann::json::array()}}, {}};
  std::string body;
  body += section_figures(c);
  body += section_pod(c);
  body += section_tracking(c);
  body += section_forces(c);
  body += section_ribs(c);
  body += section_mesh3d(c);
  body += section_volumes(c);
  body += section_dhash(c);
  body += section_provenance(c, provenance);
  body += section_missing(c);

  std::string sections;
  for (const auto& id : section_ids()) sections += (sections.empty() ? "" : " ") + id;
  Report r;
  r.missing = inv.missing;
  r.html = "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" "
           "content=\"width=device-width, initial-scale=1\"><title>robus scan report: " +
           escape_html(inv.dir) + "</title><style>" + detail::report_page_css() + "</style></head><body data-sections=\"" +
           sections + "\">" + page_header(inv, provenance) + "<main>" + body + "</main><footer>robus scan-report " +
           escape_html(provenance.value("version", "")) +
           " &middot; self-contained page, nothing is fetched &middot; <span id=\"selfcheck\" "
           "data-status=\"pending\">self-check pending</span></footer><script>" +
           detail::report_page_js() + "</script></body></html>\n";

  nlohmann::json figs = nlohmann::json::array();
  for (const auto& f : figures) figs.push_back(figure_json(f));
  nlohmann::json experiments = nlohmann::json::array();
  if (inv.replay) experiments.push_back("replay");
  if (inv.autonomous) experiments.push_back("autonomous");
  c.display["max_points"] = options.max_points;
  c.display["max_triangles"] = options.max_triangles;
  c.display["html_bytes"] = r.html.size();
  c.display["build_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.json = {{"format", "robus-scan-report"},
            {"format_version", "1.0"},
            {"session", inv.dir},
            {"experiments", experiments},
            {"present", inv.present},
            {"missing", missing_json(inv.missing)},
            {"figures", figs},
            {"display", c.display},
            {"inputs", in.provenance},
            {"provenance", provenance}};
  return r;
}

void write_report(const Report& report, const std::string& html_path, const std::string& json_path, bool force) {
  // Both checked before either is written, so a refused overwrite leaves neither behind.
  check_output_writable(html_path, force);
  check_output_writable(json_path, force);
  const auto errors = io::schema_errors(report.json, "scan-report");
  if (!errors.empty()) throw RuntimeFailure("report.json does not match its schema (a robus bug): " + errors[0]);
  write_text_output(html_path, report.html, force);
  io::write_json_output(json_path, report.json, "scan-report", force);
}

}  // namespace robus::report
