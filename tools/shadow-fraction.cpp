// shadow-fraction: the fraction of shadowed image area in a scan session (acoustic shadows of
// bone, measured from the images), optionally against the digital phantom's shadow truth.
#include <optional>

#include <opencv2/imgcodecs.hpp>

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "io/session.h"
#include "plan/rib_sweeps.h"
#include "bench/simulated_probe.h"
#include "scan/shadow_report.h"

using namespace robus;

int main(int argc, char** argv) {
  Command cmd("shadow-fraction",
              "Fraction of the imaged area in acoustic shadow (beneath bone) in the frames of a scan session.");
  std::string session_path, near_ribs, picture;
  scan::ShadowReportOptions o;
  std::vector<double> time_range;
  auto& cli = cmd.cli();
  cli.add_option("SESSION", session_path, "Scan session with ultrasound frames (.h5)")->required();
  cmd.add_output("Report JSON (- for stdout)", false, "-");
  cli.add_flag("--truth", o.truth, "Compare with the digital phantom's geometric shadow truth (simulated sessions)");
  cli.add_option("--near-ribs", near_ribs,
                 "Only frames whose probe lies within --within of the rib boundary of this RIBS.json "
                 "(left reversed, start, right)");
  cli.add_option("--within", o.within_m, "Distance from the boundary for --near-ribs (m)")->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cli.add_option("--time", time_range, "Only frames with T0 <= t <= T1 (s): T0,T1")->delimiter(',')->expected(2);
  cli.add_option("--bright", o.detect.bright_level, "Grey level of a strong reflector")->capture_default_str()
      ->check(CLI::Range(1, 255));
  cli.add_option("--dark", o.detect.dark_level, "Running-mean grey level below which a pixel is dark")
      ->capture_default_str()->check(CLI::Range(1, 255));
  cli.add_option("--smoothing", o.detect.smoothing_px, "Running-mean window along each beam (samples of 1 px)")
      ->capture_default_str()->check(CLI::Range(1, 101));
  cli.add_option("--gap", o.detect.max_gap_px, "The dark run starts at most this many samples below the reflector")
      ->capture_default_str()->check(CLI::Range(0, 100));
  cli.add_option("--min-run", o.detect.min_run_px,
                 "A dark run that does not reach the end of its beam must be this long (samples of 1 px)")
      ->capture_default_str()->check(CLI::Range(1, 10000));
  cli.add_option("--picture", picture, "PNG of the most shadowed frames: the measure tinted red, the truth outlined");

  return cmd.main(argc, argv, [&] {
    check_output_writable(cmd.output(), cmd.force());
    if (!picture.empty()) {
      if (file_extension(picture) != "png") throw UsageError(picture + ": --picture must be a .png file");
      check_output_writable(picture, cmd.force());
    }
    if (!time_range.empty()) {
      if (!(time_range[0] <= time_range[1])) throw UsageError("--time: T0 must not exceed T1");
      o.t_from_s = time_range[0];
      o.t_to_s = time_range[1];
    }
    if (!near_ribs.empty()) o.near = plan::read_rib_boundary(near_ribs).chain();
    io::SessionRequirements req;
    req.ultrasound = true;
    req.probe_pose = o.truth || !o.near.empty();
    const io::Session session = io::read_session(session_path, req);
    // Frames of the digital phantom's simulated probe are recognised by their calibration; only
    // --truth brings in the phantom's shadow truth.
    std::optional<bench::SimulatedProbe> simulated_probe;
    if (session.ultrasound && session.ultrasound->width >= 2 && session.ultrasound->height >= 2) {
      simulated_probe.emplace(session.ultrasound->width, session.ultrasound->height);
      o.probe = &*simulated_probe;
      if (o.truth) o.truth_source = &*simulated_probe;
    }
    const scan::ShadowReport rep = scan::measure_shadows(session, session_path, o);
    if (rep.frames_used == 0) throw RuntimeFailure(session_path + ": no frame with an image in the selection");
    auto j = scan::shadow_report_json(rep, o);
    j["session"] = session_path;
    if (!near_ribs.empty()) j["options"]["near_ribs"] = near_ribs;
    j["provenance"] = provenance().to_json();
    log::info(rep.frames_used, " of ", rep.frames_total, " frames (", rep.frames_empty, " without image, ",
              rep.frames_outside_selection, " outside the selection): shadowed ", 100.0 * rep.fraction(), " % of the imaged area",
              o.truth ? " (truth " + std::to_string(100.0 * rep.truth_fraction()) + " %)" : std::string());
    if (!picture.empty()) {
      AtomicOutput out(picture, cmd.force());
      if (!cv::imwrite(out.temp_path(), rep.picture)) throw RuntimeFailure(picture + ": cannot write PNG");
      out.commit();
    }
    io::write_json_output(cmd.output(), j, "shadow-report", cmd.force());
  });
}
