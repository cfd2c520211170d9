// compare-sessions: the paper's comparison of freehand and robotically acquired images at
// matched probe poses: for chosen frames of FIRST, the frame of SECOND at the most similar pose,
// the dHash Hamming matrix of the images normalised by the distance between two FIRST images,
// and how much closer each matching image is than the opposite one.
#include <memory>

#include <opencv2/imgcodecs.hpp>

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "io/session.h"
#include "scan/session_comparison.h"

using namespace robus;

namespace {

struct Options {
  std::string first, second, figure;
  std::vector<std::string> at;
  std::vector<std::string> normalize_by;
  scan::SessionComparisonOptions comparison;
};

// "F2" -> 1, "S1" -> n (image order F1..Fn, S1..Sn).
std::size_t image_index(const std::string& id, std::size_t n) {
  std::size_t k = 0, used = 0;
  if (id.size() >= 2 && (id[0] == 'F' || id[0] == 'S' || id[0] == 'f' || id[0] == 's')) {
    try {
      k = std::stoul(id.substr(1), &used);
    } catch (const std::exception&) {
      used = 0;
    }
  }
  if (used == 0 || used != id.size() - 1 || k < 1 || k > n)
    throw UsageError("--normalize-by " + id + ": expected an image F1..F" + std::to_string(n) + " or S1..S" +
                     std::to_string(n));
  return (id[0] == 'F' || id[0] == 'f') ? k - 1 : n + k - 1;
}

std::string base_name(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

void run(const Command& cmd, Options& o) {
  check_output_writable(cmd.output(), cmd.force());
  if (!o.figure.empty()) {
    if (file_extension(o.figure) != "png") throw UsageError(o.figure + ": --figure must be a .png file");
    check_output_writable(o.figure, cmd.force());
  }
  std::vector<scan::ViewSpec> views;
  for (const auto& a : o.at) views.push_back(scan::parse_view_spec(a));
  if (views.size() < 2)
    throw UsageError("at least 2 --at views are needed (given " + std::to_string(views.size()) +
                     "): the distances are normalised by the distance between two different FIRST images");
  if (!o.normalize_by.empty()) {
    o.comparison.normalize_i = image_index(o.normalize_by[0], views.size());
    o.comparison.normalize_j = image_index(o.normalize_by[1], views.size());
    if (o.comparison.normalize_i == o.comparison.normalize_j)
      throw UsageError("--normalize-by needs two different images");
  }

  io::SessionRequirements req;
  req.ultrasound = true;
  req.probe_pose = true;
  req.skip_pixels = true;  // only the chosen frames are read
  const io::Session first = io::read_session(o.first, req);
  const io::Session second = io::read_session(o.second, req);
  log::info("FIRST ", o.first, ": ", first.ultrasound->size(), " frames, ", first.annotations.size(),
            " annotations; SECOND ", o.second, ": ", second.ultrasound->size(), " frames");

  const scan::SessionComparison c = scan::compare_sessions(first, o.first, second, o.second, views, o.comparison);
  nlohmann::json j = {{"inputs", {{"first", o.first}, {"second", o.second}}}};
  j.update(c.to_json(o.comparison));
  j["provenance"] = provenance().to_json();
  const auto problems = io::schema_errors(j, "compare-sessions");
  if (!problems.empty()) throw RuntimeFailure("result does not match schema compare-sessions: " + problems.front());

  // The picture is committed only once the JSON is written: an error leaves neither.
  std::unique_ptr<AtomicOutput> picture;
  if (!o.figure.empty()) {
    picture = std::make_unique<AtomicOutput>(o.figure, cmd.force());
    const cv::Mat fig = scan::render_comparison(c, base_name(o.first), base_name(o.second));
    if (!cv::imwrite(picture->temp_path(), fig)) throw RuntimeFailure(o.figure + ": cannot write PNG");
  }
  io::write_json_output(cmd.output(), j, "compare-sessions", cmd.force());
  if (picture) {
    picture->commit();
    log::info("wrote ", o.figure);
  }
  log::info(c.summary());
}

}  // namespace

int main(int argc, char** argv) {
  Command cmd("compare-sessions",
              "The paper's image comparison at matched poses: for chosen frames of FIRST (e.g. a freehand exam), "
              "the frame of SECOND (e.g. the robot's replay) at the most similar probe pose, the normalised dHash "
              "Hamming matrix of the 2n images, and how much closer each matching image is than the opposite one.\n\n"
              "Pose of a frame: the probe pose interpolated at the frame time (linear + slerp), composed with the "
              "session's image_to_probe, at the image centre, so sessions of different calibrations compare image "
              "planes. Pose distance: d = sqrt(|p1 - p2|^2 + (rho * theta)^2), theta the angle between the two image "
              "frames, rho = --rotation-scale. Candidates: frames with a valid pose and, if the session has a wrench, "
              "|F| > --contact-force.\n\n"
              "Views (--at, at least 2): 'ORGAN PLANE' = among FIRST's candidate frames inside the annotations of "
              "that organ and plane (organ: exact, else a prefix or a whole word, e.g. 'liver', 'kidney'; '_' = ' ') "
              "and all of SECOND's candidates, the pair with the smallest d (ties: lowest FIRST frame, then lowest "
              "SECOND frame); 't=SECONDS' = FIRST's frame nearest in time; 'frame=INDEX' = that FIRST frame; for "
              "these two SECOND's nearest candidate.\n\n"
              "Images F1..Fn (FIRST), S1..Sn (SECOND). Distances are divided by d(F1, F2) (--normalize-by). "
              "Reduction of view i = (d(Fi, S_opposite) - d(Fi, Si)) / d(Fi, S_opposite) * 100, the opposite being "
              "the other view's S image for 2 views, the nearest non-matching S image for more; the paper: "
              "72.7 % (pancreas transverse), 66.7 % (liver sagittal).");
  Options o;
  auto& cli = cmd.cli();
  cli.add_option("FIRST", o.first, "Session whose frames are chosen (.h5: ultrasound, probe_pose, annotations), "
                                   "e.g. the freehand exam")
      ->required();
  cli.add_option("SECOND", o.second, "Session searched for the most similar poses (.h5: ultrasound, probe_pose), "
                                     "e.g. the robotic replay")
      ->required();
  cli.add_option("--at", o.at, "A view (repeat, at least 2): 'ORGAN PLANE' (an annotation of FIRST, e.g. "
                               "'pancreas transverse'), t=SECONDS or frame=INDEX (FIRST's ultrasound frames)")
      ->required()
      ->expected(1)
      ->allow_extra_args(false)
      ->take_all();
  cmd.add_output("Result JSON (schemas/compare-sessions.schema.json; - for stdout)", false, "-");
  cli.add_option("--figure", o.figure, "PNG of the paper's figure: the 2 x n images and the normalised matrix");
  cli.add_option("--rotation-scale", o.comparison.rotation_scale_m,
                 "rho of the pose distance (m per rad): a point this deep moves rho * theta")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 10.0));
  cli.add_option("--contact-force", o.comparison.contact_force_N,
                 "|F| above which the probe is in contact (N; sessions with a wrench)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  cli.add_option("--max-gap", o.comparison.max_gap_s,
                 "Pose interpolation refuses a frame whose neighbouring poses are farther (s)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 100.0));
  cli.add_option("--normalize-by", o.normalize_by, "The two images whose distance normalises (default F1 F2)")
      ->expected(2)
      ->allow_extra_args(false);
  return cmd.main(argc, argv, [&] { run(cmd, o); });
}
