// dhash-compare: distance-based hashes (dHash) of ultrasound images and their Hamming
// distances, as the paper compares freehand and robotically acquired images.
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/provenance.h"
#include "image/dhash.h"
#include "image/hamming_index.h"
#include "image/image_set.h"
#include "io/json_schema.h"

using namespace robus;

namespace {

struct Options {
  std::vector<std::string> images;
  std::string session;
  std::vector<std::size_t> frames;
  std::vector<std::size_t> normalize_by;
  std::vector<std::string> nearest_in;
  std::string heatmap;
  int threads = 0;
  std::size_t max_matrix = 2000;
};

nlohmann::json describe(const std::vector<image::ImageSource>& sources, const std::vector<image::Hash64>& hashes) {
  nlohmann::json list = nlohmann::json::array();
  for (std::size_t i = 0; i < sources.size(); ++i) {
    nlohmann::json e = {{"source", sources[i].label()}, {"dhash", image::to_hex(hashes[i])}};
    if (sources[i].frame) e["frame"] = *sources[i].frame;
    list.push_back(std::move(e));
  }
  return list;
}

void run(const Command& cmd, const Options& o) {
  check_output_writable(cmd.output(), cmd.force());
  if (!o.heatmap.empty()) check_output_writable(o.heatmap, cmd.force());
  if (!o.frames.empty() && o.session.empty()) throw UsageError("--frames needs --session");

  std::vector<image::ImageSource> queries = image::expand_sources(o.images);
  if (!o.session.empty()) {
    if (!image::is_session_path(o.session))
      throw InputError(o.session, "--session expects a session file (.h5)");
    auto more = image::expand_sources({o.session}, o.frames);
    queries.insert(queries.end(), more.begin(), more.end());
  }
  if (queries.empty()) throw UsageError("no images given (IMAGE... or --session)");
  if (o.normalize_by.size() == 2) {
    for (std::size_t k : o.normalize_by)
      if (k >= queries.size())
        throw UsageError("--normalize-by index " + std::to_string(k) + " is out of range (" +
                         std::to_string(queries.size()) + " images)");
  }

  log::info("hashing ", queries.size(), " image(s)");
  const auto hashes = image::hash_sources(queries, o.threads);
  nlohmann::json result;
  result["images"] = describe(queries, hashes);

  const std::size_t n = queries.size();
  const bool matrix = n <= o.max_matrix;
  if (!matrix && o.nearest_in.empty())
    throw UsageError(std::to_string(n) + " images make too large a matrix (--max-matrix " +
                     std::to_string(o.max_matrix) + "); use --nearest-in for large sets");
  std::vector<int> dist;
  if (matrix) {
    dist = image::hamming_matrix(hashes);
    nlohmann::json rows = nlohmann::json::array();
    for (std::size_t i = 0; i < n; ++i) rows.push_back(std::vector<int>(dist.begin() + i * n, dist.begin() + (i + 1) * n));
    result["hamming"] = rows;
  }
  std::vector<double> shown(dist.begin(), dist.end());
  std::string title = "Hamming distance between dHashes";
  if (o.normalize_by.size() == 2) {
    if (!matrix) throw UsageError("--normalize-by needs the pairwise matrix (too many images)");
    const std::size_t a = o.normalize_by[0], b = o.normalize_by[1];
    const int d = dist[a * n + b];
    if (d == 0)
      throw InputError(queries[a].label(), "has the same dHash as " + queries[b].label() +
                                               ": cannot normalise by a zero distance");
    nlohmann::json rows = nlohmann::json::array();
    for (std::size_t i = 0; i < n; ++i) {
      std::vector<double> r(n);
      for (std::size_t j = 0; j < n; ++j) r[j] = shown[i * n + j] = dist[i * n + j] / static_cast<double>(d);
      rows.push_back(r);
    }
    result["normalized"] = rows;
    result["normalization"] = {{"i", a}, {"j", b}, {"distance", d}};
    title = "Hamming distance / distance(" + std::to_string(a) + ", " + std::to_string(b) + ")";
  }

  if (!o.nearest_in.empty()) {
    const auto base = image::expand_sources(o.nearest_in);
    if (base.empty()) throw UsageError("--nearest-in names no images");
    log::info("hashing ", base.size(), " database image(s)");
    const auto base_hashes = image::hash_sources(base, o.threads);
    const image::HammingIndex index(base_hashes);
    const auto matches = index.nearest_all(hashes, o.threads);
    nlohmann::json list = nlohmann::json::array();
    for (std::size_t i = 0; i < matches.size(); ++i) {
      const auto& m = matches[i];
      list.push_back({{"query", i},
                      {"source", queries[i].label()},
                      {"match", {{"index", m.index}, {"source", base[m.index].label()},
                                 {"dhash", image::to_hex(base_hashes[m.index])}, {"distance", m.distance}}}});
    }
    result["nearest"] = list;
    result["database_size"] = base.size();
  }
  result["provenance"] = provenance().to_json();

  if (!o.heatmap.empty()) {
    if (!matrix) throw UsageError("--heatmap needs the pairwise matrix (too many images)");
    std::vector<std::string> labels;
    for (const auto& q : queries) labels.push_back(q.label());
    const cv::Mat pic = image::render_heatmap(shown, n, labels, title);
    AtomicOutput out(o.heatmap, cmd.force());
    if (!cv::imwrite(out.temp_path(), pic)) throw RuntimeFailure(o.heatmap + ": cannot write PNG");
    out.commit();
    log::info("wrote ", o.heatmap);
  }
  io::write_json_output(cmd.output(), result, "dhash-compare", cmd.force());
}

}  // namespace

int main(int argc, char** argv) {
  Command cmd("dhash-compare",
              "dHash (bit-compatible with Python imagehash.dhash) of images and session frames, "
              "their pairwise Hamming distances, and nearest-neighbour search in another set.");
  Options o;
  auto& cli = cmd.cli();
  cli.add_option("IMAGE", o.images, "PNG/JPEG/BMP files, or session files (.h5: all frames)");
  cli.add_option("--session", o.session, "Session file whose ultrasound frames are added");
  cli.add_option("--frames", o.frames, "Frame indices of --session (comma-separated; default all)")
      ->delimiter(',');
  cli.add_option("--normalize-by", o.normalize_by,
                 "Divide distances by the distance between images I and J (the paper: the two different freehand images)")
      ->expected(2);
  cli.add_option("--nearest-in", o.nearest_in,
                 "For every image, the closest one (Hamming) in this set of files/sessions")
      ->expected(1, -1);
  cli.add_option("--heatmap", o.heatmap, "PNG picture of the (normalised) distance matrix");
  cli.add_option("--threads", o.threads, "Worker threads for decoding and hashing (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
  cli.add_option("--max-matrix", o.max_matrix, "Largest image count for the pairwise matrix")
      ->capture_default_str();
  cmd.add_output("Result JSON (- for stdout)", false, "-");
  return cmd.main(argc, argv, [&] { run(cmd, o); });
}
