// trim-scan: condense a full freehand scan into a replayable survey reference - transitions and
// redundant sections removed, the kept sections joined by lift-off / approach bridges.
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "image/image_set.h"
#include "io/json_schema.h"
#include "io/session.h"
#include "io/session_writer.h"
#include "scan/trim.h"

using namespace robus;

int main(int argc, char** argv) {
  Command cmd("trim-scan",
              "Keep the annotated areas of interest of a freehand scan, drop sections that re-image an area already "
              "imaged (similar pose and dHash), join the rest with lift-off / approach bridges.");
  auto& cli = cmd.cli();
  std::string input, annotations_path, report_path;
  scan::TrimOptions o;
  double angle_deg = o.angle_tolerance_rad * 180.0 / 3.14159265358979323846;
  cli.add_option("SESSION", input, "Full scan (session .h5 with probe_pose, wrench; ultrasound for the image test)")->required();
  cmd.add_output("Trimmed session TRIMMED.h5");
  cli.add_option("--annotations", annotations_path, "Areas of interest JSON (schemas/annotations.schema.json) instead of the "
                                                    "session's narration");
  cli.add_option("--report", report_path, "Report JSON (- for stdout): times, distances, kept/removed sections, coverage");
  cli.add_option("--section", o.section_s, "Length of the sections judged for redundancy (s)")->capture_default_str()
      ->check(CLI::Range(0.1, 60.0));
  cli.add_option("--contact-force", o.contact_force_N, "|F| above which the probe is on the skin (N)")->capture_default_str()
      ->check(CLI::Range(0.0, 100.0));
  cli.add_option("--position-tolerance", o.position_tolerance_m, "Similar pose: face centres within (m)")->capture_default_str()
      ->check(CLI::Range(1e-4, 0.1));
  cli.add_option("--angle-tolerance", angle_deg, "Similar pose: orientations within (deg)")->capture_default_str()
      ->check(CLI::Range(0.1, 90.0));
  cli.add_option("--dhash-threshold", o.dhash_threshold, "Similar images: dHash distance at most (bits of 64)")->capture_default_str()
      ->check(CLI::Range(0, 64));
  cli.add_option("--redundant-fraction", o.redundant_fraction, "Share of a section's poses that must re-visit")->capture_default_str()
      ->check(CLI::Range(0.01, 1.0));
  cli.add_option("--revisit-gap", o.min_revisit_gap_s, "A re-visit comes at least this long after (s)")->capture_default_str()
      ->check(CLI::Range(0.0, 600.0));
  cli.add_option("--fill-gap", o.fill_gap_s, "Keep redundant runs up to this long between kept sections of one area (s)")
      ->capture_default_str()->check(CLI::Range(0.0, 60.0));
  cli.add_option("--lift", o.lift_height_m, "Bridge lift-off height (m)")->capture_default_str()->check(CLI::Range(0.005, 0.2));
  cli.add_option("--lift-time", o.lift_duration_s, "Bridge lift-off and approach time (s)")->capture_default_str()
      ->check(CLI::Range(0.1, 10.0));
  cli.add_option("--travel-speed", o.travel_speed_m_s, "Bridge speed through the air (m/s)")->capture_default_str()
      ->check(CLI::Range(0.005, 1.0));
  cli.add_option("--turn-rate", o.travel_turn_rate_rad_s, "Bridge: peak rate of turning the probe (rad/s)")->capture_default_str()
      ->check(CLI::Range(0.01, 10.0));

  return cmd.main(argc, argv, [&] {
    if (cmd.output() == "-") throw UsageError("trim-scan writes an HDF5 session: give -o TRIMMED.h5");
    if (file_extension(cmd.output()) != "h5") throw UsageError(cmd.output() + ": output must end in .h5");
    check_output_writable(cmd.output(), cmd.force());
    if (!report_path.empty()) check_output_writable(report_path, cmd.force());
    o.angle_tolerance_rad = angle_deg * 3.14159265358979323846 / 180.0;
    // The frames are streamed: hashed a batch at a time, then copied a batch at a time.
    io::SessionRequirements req;
    req.probe_pose = req.wrench = true;
    req.skip_pixels = true;
    const io::Session s = io::read_session(input, req);
    const auto hashes = s.ultrasound && s.ultrasound->size() ? image::hash_sources(image::expand_sources({input}))
                                                              : std::vector<image::Hash64>{};
    const auto areas = annotations_path.empty() ? std::vector<io::Annotation>{} : scan::read_annotations(annotations_path);
    auto r = scan::trim_scan(s, areas, o, input, hashes);
    r.trimmed.metadata["trim"]["source"] = input;
    io::write_session(cmd.output(), r.trimmed, cmd.force(), io::frames_from_session(input, r.frame_sources));
    log::info(input, ": ", r.full_time_s, " s -> ", r.trimmed_time_s, " s, ", r.full_distance_m, " m -> ",
              r.trimmed_distance_m, " m; kept ", r.kept.size(), ", removed ", r.removed.size(), ", bridges ", r.bridges.size());
    if (!report_path.empty()) {
      auto j = r.report();
      j["input"] = input;
      j["output"] = cmd.output();
      j["options"] = o.to_json();
      j["provenance"] = provenance().to_json();
      io::write_json_output(report_path, j, "trim-report", cmd.force());
    }
  });
}
