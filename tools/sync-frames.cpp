// sync-frames: one pose per image. Image timestamps are the master clock; poses are
// interpolated to each image time (linear translation, shortest-arc slerp), frames without a
// usable pose are flagged and counted.
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/provenance.h"
#include "core/errors.h"
#include "core/log.h"
#include "io/json_schema.h"
#include "io/session.h"
#include "volume/frame_sync.h"
#include "volume/plus_config.h"

int main(int argc, char** argv) {
  robus::Command cmd("sync-frames",
                     "Interpolate the probe pose to every image time; write tracked frames (.h5 session, "
                     "or a PLUS sequence .mha/.nrrd).");
  std::string input, report, plus_config, reference;
  robus::volume::FrameSyncOptions options;
  cmd.cli().add_option("SESSION", input, "Session (.h5) with ultrasound and probe_pose, or a PLUS sequence (.mha, .nrrd)")->required();
  cmd.add_output("Tracked frames: .h5, .mha or .nrrd");
  cmd.cli().add_option("--time-offset", options.time_offset_s, "Pose time = image time + S (s)")->capture_default_str();
  cmd.cli().add_option("--max-gap", options.max_gap_s, "Refuse a frame whose neighbouring poses are more than S away (s)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd.cli().add_option("--plus-config", plus_config, "PLUS configuration (ImageToProbe), needed for .h5 output from a PLUS sequence");
  cmd.cli().add_option("--reference", reference, "Frame of the output probe pose for .h5 from a PLUS sequence (default Reference)");
  cmd.cli().add_option("--report", report, "Write a JSON report of the synchronisation (- for stdout)");

  return cmd.main(argc, argv, [&] {
    const std::string out_ext = robus::file_extension(cmd.output());
    if (out_ext != "h5" && out_ext != "mha" && out_ext != "nrrd")
      throw robus::UsageError(cmd.output() + ": output must end in .h5, .mha or .nrrd");
    robus::check_output_writable(cmd.output(), cmd.force());
    if (!report.empty()) robus::check_output_writable(report, cmd.force());
    const std::string in_ext = robus::file_extension(input);
    robus::volume::FrameSyncResult res;
    robus::io::Session session;
    const bool from_session = in_ext == "h5" || in_ext == "hdf5";
    if (from_session) {
      robus::io::SessionRequirements req;
      req.ultrasound = true;
      req.probe_pose = true;
      req.skip_pixels = out_ext == "h5";  // an .h5 output copies the frames from the file, a run at a time
      session = robus::io::read_session(input, req);
      res = robus::volume::sync_session(session, input, options);
    } else if (in_ext == "mha" || in_ext == "mhd" || in_ext == "nrrd") {
      res = robus::volume::sync_sequence(robus::volume::read_plus_sequence(input), options);
    } else {
      throw robus::UsageError(input + ": input must be a session (.h5) or a PLUS sequence (.mha, .nrrd)");
    }
    if (!plus_config.empty())
      for (const auto& [name, m] : robus::volume::read_plus_config(plus_config).transforms)
        if (!res.frames.transforms.count(name)) res.frames.static_transforms[name] = m;
    if (res.frames_valid == 0)
      throw robus::InputError(input, "no frame has a usable pose (" + res.to_json().dump() + ")");
    const nlohmann::json frame_sync = {{"time_offset_s", options.time_offset_s}, {"max_gap_s", options.max_gap_s},
                                       {"source", input}, {"counts", res.to_json()}};
    if (out_ext == "h5" && from_session) {
      robus::volume::write_synced_session(session, input, res, frame_sync, cmd.output(), cmd.force());
    } else if (out_ext == "h5") {
      robus::io::Session out = robus::volume::session_from_tracked(res.frames, reference.empty() ? "Reference" : reference);
      out.metadata["frame_sync"] = frame_sync;
      robus::io::write_session(cmd.output(), out, cmd.force());
    } else {
      robus::volume::write_plus_sequence(cmd.output(), res.frames, cmd.force());
    }
    robus::log::info(res.frames_valid, " of ", res.frames_total, " frames have a pose; excluded: ", res.out_of_range,
                     " outside the pose stream, ", res.gap, " across a gap > ", options.max_gap_s, " s, ",
                     res.invalid_neighbour, " next to an invalid pose, ", res.image_invalid, " invalid images");
    if (!report.empty()) {
      auto j = res.to_json();
      j["input"] = input;
      j["output"] = cmd.output();
      j["time_offset_s"] = options.time_offset_s;
      j["max_gap_s"] = options.max_gap_s;
      j["provenance"] = robus::provenance().to_json();
      robus::io::write_json_output(report, j, "sync-frames-report", cmd.force());
    }
  });
}
