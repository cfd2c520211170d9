#pragma once
// scan-report: one page (HTML, self-contained, opens offline) and one JSON of every figure of a
// session directory (docs/sessions.md), each beside the paper's value. A stage whose files are
// missing gets a box on the page that names the file and the make command that makes it; only a
// directory without any session file, or a present file that is malformed, is an input error.
#include <cstddef>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "report/session_files.h"

namespace robus::report {

struct ReportOptions {
  std::string session_dir;
  std::size_t max_points = 1500;      // per chart series (min/max decimation)
  std::size_t max_triangles = 20000;  // of the 3D view's mesh
};

struct Report {
  nlohmann::json json;  // matches schemas/scan-report.schema.json
  std::string html;
  std::vector<MissingFile> missing;
};

// Reads the session and builds both documents (writes nothing). The sections of the page, by id:
// figures, pod, tracking, forces, ribs, mesh3d, volumes, dhash, provenance, missing.
Report build_report(const ReportOptions& options);

// The page's section ids, in page order.
const std::vector<std::string>& section_ids();

// Writes report.json (checked against its schema) and the page, each atomically.
void write_report(const Report& report, const std::string& html_path, const std::string& json_path, bool force);

}  // namespace robus::report
