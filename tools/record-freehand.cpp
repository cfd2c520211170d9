// record-freehand: record an expert's freehand scan - contact force (ATI Net F/T over RDT or the
// SAI Redis keys), tracked probe pose (OpenIGTLink from PLUS / 3D Slicer), ultrasound images
// (OpenIGTLink IMAGE or an OpenCV capture) and typed narration - into a session file, crash-safely.

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "core/stop_signals.h"
#include "io/json_schema.h"
#include "record/recorder.h"
#include "bench/simulated_rig.h"

using namespace robus;

namespace {

nlohmann::json report_json(const record::RecordingResult* r, const record::ConversionReport& c, const std::string& out) {
  nlohmann::json j;
  j["output"] = out;
  j["wrench_samples"] = c.wrench_samples;
  j["pose_samples"] = c.pose_samples;
  j["images"] = c.images;
  j["annotations"] = c.annotations;
  j["events"] = c.events;
  j["last_sample_t_s"] = c.last_t_s;
  j["pose_invalid_entries"] = c.invalid_poses;
  j["pose_dropout_entries"] = c.pose_dropout_entries;
  j["conversion_s"] = c.seconds;
  j["conversion_cpu_s"] = c.cpu_seconds;
  j["clean_stop"] = c.clean_stop;
  if (!c.tail_problem.empty()) j["journal_tail"] = c.tail_problem;
  if (r) {
    j["duration_s"] = r->duration_s;
    j["counters"] = r->counters;
    j["stopped_by_signal"] = r->stopped_by_signal;
  }
  j["provenance"] = provenance().to_json();
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  Command cmd("record-freehand",
              "Record a freehand scan: F/T (netft:// RDT or redis:// SAI keys), tracked pose and images "
              "(igtl:// PLUS/Slicer, or opencv:DEVICE_OR_FILE), narration typed on stdin. Ctrl-C stops.");
  auto& cli = cmd.cli();
  cmd.add_output("Session file SESSION.h5 (journal SESSION.h5.journal while recording)");
  record::SourceUrls urls;
  std::string calibration_path, recover, report_path;
  double duration = 0.0, time_scale = 1.0;
  bool simulate = false, no_bias = false, no_narration = false;
  std::uint64_t seed = 1;
  cli.add_option("--ft", urls.ft, "F/T source: netft://HOST[:PORT] (RDT, port 49152) or redis://HOST[:PORT][/KEY_PREFIX]");
  cli.add_option("--tracker", urls.tracker, "Tracker: igtl://HOST[:PORT] (OpenIGTLink TRANSFORM/TDATA, port 18944)");
  cli.add_option("--probe-name", urls.probe_name, "TRANSFORM device / TDATA element name of the probe marker")
      ->capture_default_str();
  cli.add_option("--images", urls.images, "Images: igtl (IMAGE messages on the --tracker connection) or opencv:DEVICE_OR_FILE");
  cli.add_option("--image-name", urls.image_name, "Only IMAGE messages of this device name (e.g. Image_Reference)");
  cli.add_option("--calibration", calibration_path, "Calibration JSON (marker_to_probe, sensor_to_probe, tracker_to_phantom, "
                                                    "image_to_probe, ft counts; schemas/freehand-calibration.schema.json)");
  cli.add_option("--duration", duration, "Stop after S seconds (default: at Ctrl-C / SIGTERM; with --simulate: the exam)")
      ->check(CLI::Range(0.0, 1e6));
  cli.add_flag("--no-bias", no_bias, "Do not send the Net F/T bias (zero) request at start");
  cli.add_flag("--no-narration", no_narration, "Do not read narration lines from stdin");
  cli.add_flag("--simulate", simulate, "Record the digital phantom's expert, played in real time through loopback "
                                       "RDT and OpenIGTLink peers");
  cli.add_option("--time-scale", time_scale, "With --simulate: scale the exam's duration (1 = about six minutes)")
      ->capture_default_str()->check(CLI::Range(0.01, 10.0));
  cli.add_option("--seed", seed, "With --simulate: seed of the exam")->capture_default_str();
  cli.add_option("--recover", recover, "Convert the journal JOURNAL a killed recording left behind into -o SESSION.h5");
  cli.add_option("--report", report_path, "Write a JSON summary (counts, drops, events; - for stdout)");

  return cmd.main(argc, argv, [&] {
    if (!report_path.empty()) check_output_writable(report_path, cmd.force());
    if (!recover.empty()) {
      stop_on_signals();  // Ctrl-C stops the conversion cleanly: no partial session, the journal as it was
      const auto c = record::recover_journal(recover, cmd.output(), cmd.force(), !cmd.quiet());
      log::info("recovered ", cmd.output(), ": ", c.wrench_samples, " force samples, ", c.pose_samples, " poses, ",
                c.images, " images up to t = ", c.last_t_s, " s in ", c.seconds, " s", c.tail_problem.empty() ? "" : " (" + c.tail_problem + ")");
      if (!report_path.empty()) io::write_json_output(report_path, report_json(nullptr, c, cmd.output()), "record-freehand-report", cmd.force());
      return;
    }
    mark_not_reproducible("a live recording: the samples and their arrival times come from the devices");
    record::RecorderOptions o;
    o.output = cmd.output();
    o.force = cmd.force();
    o.status_line = !cmd.quiet();
    o.narration_from_stdin = !no_narration;
    o.duration_s = duration;
    std::unique_ptr<bench::SimulatedRig> rig;
    if (simulate) {
      if (!urls.ft.empty() || !urls.tracker.empty() || !urls.images.empty() || !calibration_path.empty())
        throw UsageError("--simulate brings its own sensors: drop --ft, --tracker, --images and --calibration");
      bench::SimulatedRigOptions so;
      so.seed = seed;
      so.time_scale = time_scale;
      log::info("simulating the expert's exam ...");
      rig = std::make_unique<bench::SimulatedRig>(so);
      bench::configure_for_rig(o, *rig);
      log::info("exam of ", rig->duration_s(), " s on loopback: RDT port ", rig->ft_port(), ", OpenIGTLink port ",
                rig->igtl_port());
    } else {
      if (!calibration_path.empty()) o.calibration = record::read_calibration(calibration_path);
      urls.bias = !no_bias;
      record::configure_sources(o, urls);
    }

    const auto r = record::record_freehand(o, stop_on_signals());
    log::info("wrote ", o.output, ": ", r.duration_s, " s, ", r.report.wrench_samples, " force samples, ",
              r.report.pose_samples, " poses (", r.report.invalid_poses, " INVALID), ", r.report.images, " images, ",
              r.report.annotations, " annotations (converted in ", r.report.seconds, " s); ",
              "dropped ft ", r.counters["ft"]["dropped"].get<std::uint64_t>(), ", events ", r.report.events);
    if (!report_path.empty()) io::write_json_output(report_path, report_json(&r, r.report, o.output), "record-freehand-report", cmd.force());
  });
}
