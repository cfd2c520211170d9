#pragma once
// The sections of the report page, each a function of the session's inputs that returns the
// section's HTML (a <section class="rs" id=...>) and notes what it decimated.
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/session.h"
#include "report/figures.h"
#include "report/scan_report.h"
#include "report/session_inputs.h"

namespace robus::report {

struct PageContext {
  const SessionInputs& in;
  const ReportOptions& options;
  const std::vector<Figure>& figures;
  nlohmann::json display = {{"plots", nlohmann::json::array()}};  // what was decimated, for report.json
  std::map<std::string, io::Session> sessions;  // session files read so far (no pixels)

  // The session file `name` (read once, without pixels).
  const io::Session& session(const std::string& name);
};

std::string section_figures(PageContext& c);
std::string section_pod(PageContext& c);
std::string section_tracking(PageContext& c);
std::string section_forces(PageContext& c);
std::string section_ribs(PageContext& c);
std::string section_mesh3d(PageContext& c);
std::string section_volumes(PageContext& c);
std::string section_dhash(PageContext& c);
std::string section_provenance(PageContext& c, const nlohmann::json& report_provenance);
std::string section_missing(PageContext& c);

// A file's bytes as base64 (RFC 4648, with padding).
std::string base64(const std::string& bytes);
// <img> of a PNG file as a data URI; InputError when the file is not a PNG.
std::string png_img(const std::string& path, const std::string& alt, const std::string& css_class = "");

// Display of a figure value in the paper's unit (position errors in cm, like the paper).
struct DisplayValue {
  double factor = 1.0;
  std::string unit;
  int decimals = 2;
};
DisplayValue display_of(const Figure& f);

}  // namespace robus::report
