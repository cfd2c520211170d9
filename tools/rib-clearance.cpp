// rib-clearance: how far a planned path (its waypoints and probe faces) keeps from a rib
// boundary — the phantom's true costal margin (phantom-sim truth) or a RIBS.json — signed,
// negative inside the rib region.
#include <algorithm>

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "plan/rib_sweeps.h"
#include "scan/reference_trajectory.h"

using namespace robus;

int main(int argc, char** argv) {
  Command cmd("rib-clearance",
              "Signed distance of a path's waypoints and probe faces to a rib boundary (negative inside the rib region).");
  std::string path_file, truth_file, ribs_file;
  double half = 0.0225;
  auto& cli = cmd.cli();
  cli.add_option("PATH", path_file, "Planned path (PATH.json)")->required();
  cmd.add_output("Report JSON (- for stdout)", false, "-");
  auto* t = cli.add_option("--truth", truth_file, "The phantom's ground truth (phantom-sim truth: rib_boundary)");
  auto* r = cli.add_option("--ribs", ribs_file, "A rib boundary (RIBS.json) instead of the truth");
  t->excludes(r);
  cli.add_option("--face-half-length", half, "Half length of the probe face along t (m); 0 = waypoints only")
      ->capture_default_str()->check(CLI::Range(0.0, 0.1));

  return cmd.main(argc, argv, [&] {
    if (truth_file.empty() == ribs_file.empty()) throw UsageError("give --truth TRUTH.json or --ribs RIBS.json");
    check_output_writable(cmd.output(), cmd.force());
    const plan::RibBoundary boundary =
        truth_file.empty() ? plan::read_rib_boundary(ribs_file) : plan::read_truth_rib_boundary(truth_file);
    const auto ref = scan::read_path_reference(path_file, 1e9, nullptr);
    plan::TransducerPath path;
    double reach = 0.0;
    for (const auto& s : ref.samples) {
      plan::Waypoint w{s.t, s.position, s.orientation, s.force_N, s.leg};
      path.waypoints.push_back(w);
      reach = std::max(reach, std::abs(s.position.x()) + half);
    }
    const auto chain = boundary.region_chain();
    for (const auto& p : chain) reach = std::max(reach, std::abs(p.x()));
    const plan::RibRegion region(chain, reach + 0.05);
    const plan::Clearance c = plan::path_clearance(path, region, half);
    int faces_inside = 0;
    for (const auto& w : path.waypoints) {
      const Eigen::Vector3d tt = w.orientation * Eigen::Vector3d::UnitX();
      bool in = false;
      for (double k : {-1.0, -0.5, 0.0, 0.5, 1.0}) in = in || region.contains(w.position + k * half * tt);
      faces_inside += in;
    }
    nlohmann::json j = {{"format", "robus-rib-clearance"},
                        {"format_version", "1.0"},
                        {"path", path_file},
                        {"boundary", truth_file.empty() ? ribs_file : truth_file},
                        {"boundary_kind", truth_file.empty() ? "ribs" : "truth"},
                        {"definition", "signed distance in the table plane (x, z: seen from above) to the boundary polyline (extended to the lateral ends "
                                       "along its end segments), negative in the rib region (the head side of the "
                                       "boundary seen from above); the face is sampled at its ends, its centre and "
                                       "halfway, +-face_half_length_m along t"},
                        {"face_half_length_m", half},
                        {"waypoints", path.waypoints.size()},
                        {"min_waypoint_m", c.min_centre_m},
                        {"mean_waypoint_m", c.mean_centre_m},
                        {"min_face_m", c.min_face_m},
                        {"waypoints_inside", c.waypoints_inside},
                        {"faces_inside", faces_inside},
                        {"provenance", provenance().to_json()}};
    log::info(path.waypoints.size(), " waypoints: min ", 1e3 * c.min_centre_m, " mm, mean ", 1e3 * c.mean_centre_m,
              " mm from the boundary; faces >= ", 1e3 * c.min_face_m, " mm; ", c.waypoints_inside, " waypoints and ",
              faces_inside, " faces inside the rib region");
    io::write_json_output(cmd.output(), j, "rib-clearance", cmd.force());
  });
}
