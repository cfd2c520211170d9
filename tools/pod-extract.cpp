// pod-extract: the expert's contact force direction, sample by sample, by proper orthogonal
// decomposition of a sliding snapshot matrix of contact forces.
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/provenance.h"
#include "force/pod_series.h"
#include "io/json_schema.h"

int main(int argc, char** argv) {
  robus::Command cmd("pod-extract",
                     "Contact force direction n and singular values sigma1..3 per force sample "
                     "(POD of the snapshot matrix of the last N forces).");
  std::string input, summary_path;
  robus::force::ContactDirectionOptions options;
  cmd.cli().add_option("INPUT", input, "Session file (.h5, wrench stream) or CSV with header t,fx,fy,fz")
      ->required();
  cmd.add_output("Per-sample output: .h5 or .csv (header t,nx,ny,nz,sigma1,sigma2,sigma3); - for CSV on stdout");
  cmd.cli().add_option("--window", options.window, "Columns n of the snapshot matrix")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000000));
  cmd.cli().add_option("--summary", summary_path, "Write a summary JSON (- for stdout)");

  return cmd.main(argc, argv, [&] {
    robus::check_output_writable(cmd.output(), cmd.force());
    if (!summary_path.empty()) robus::check_output_writable(summary_path, cmd.force());
    if (summary_path == "-" && cmd.output() == "-")
      throw robus::UsageError("-o - and --summary - cannot both use stdout");

    const auto series = robus::force::load_force_series(input);
    robus::log::info("read ", series.t.size(), " force samples from ", input);
    robus::ProgressBar bar("pod", series.t.size());
    const auto pod = robus::force::extract_pod(series, options, [&](std::size_t done) { bar.set(done); });
    bar.finish();
    robus::force::write_pod_series(cmd.output(), pod, input, cmd.force());
    if (!summary_path.empty()) {
      auto summary = robus::force::summarize(pod);
      summary["input"] = input;
      if (!series.frame.empty()) summary["force_frame"] = series.frame;
      summary["provenance"] = robus::provenance().to_json();
      robus::io::write_json_output(summary_path, summary, "pod-summary", cmd.force());
    }
    const auto s = robus::force::summarize(pod);
    robus::log::info("mean sigma = [", s["sigma_mean_N"][0].get<double>(), ", ",
                     s["sigma_mean_N"][1].get<double>(), ", ", s["sigma_mean_N"][2].get<double>(), "] N");
  });
}
