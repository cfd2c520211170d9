// scan-report: one self-contained page and one JSON of every figure of a session directory
// (docs/sessions.md), each beside the paper's value; missing stages are named, not fatal.
#include <filesystem>

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "report/scan_report.h"

int main(int argc, char** argv) {
  robus::Command cmd("scan-report",
                     "Every figure of a session directory beside the paper's, as report.json and one "
                     "self-contained HTML page (charts, 3D view, pictures, provenance; opens offline).");
  robus::report::ReportOptions options;
  std::string json_path;
  cmd.cli().add_option("SESSION_DIR", options.session_dir, "Session directory (docs/sessions.md)")->required();
  cmd.add_output("The page (REPORT.html; - for stdout)");
  cmd.cli().add_option("--json", json_path, "Where report.json goes (default: SESSION_DIR/report.json; - for stdout)");
  cmd.cli().add_option("--max-points", options.max_points, "Points per chart series after decimation")
      ->capture_default_str()
      ->check(CLI::Range(100, 1000000));
  cmd.cli().add_option("--max-triangles", options.max_triangles, "Triangles of the 3D view's mesh after decimation")
      ->capture_default_str()
      ->check(CLI::Range(100, 5000000));

  return cmd.main(argc, argv, [&] {
    if (json_path.empty()) json_path = (std::filesystem::path(options.session_dir) / "report.json").string();
    if (json_path == "-" && cmd.output() == "-") throw robus::UsageError("-o - and --json - cannot both use stdout");
    robus::check_output_writable(cmd.output(), cmd.force());
    robus::check_output_writable(json_path, cmd.force());
    const auto report = robus::report::build_report(options);
    robus::report::write_report(report, cmd.output(), json_path, cmd.force());
    for (const auto& m : report.missing)
      robus::log::warn("missing ", m.file.name, " (", m.file.stage, "): ", m.make_command);
    robus::log::info("wrote ", cmd.output(), " (", report.html.size() / 1024, " KiB) and ", json_path, "; ",
                     report.json["figures"].size(), " figures, ", report.missing.size(), " files missing");
  });
}
