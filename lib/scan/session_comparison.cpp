#include "scan/session_comparison.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/log.h"
#include "image/image_set.h"
#include "volume/pose_interpolation.h"

namespace robus::scan {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Lower case, '_' and '-' as spaces, runs of spaces collapsed, trimmed.
std::string normalise_name(const std::string& s) {
  std::string out;
  for (char c : s) {
    char x = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (x == '_' || x == '-' || std::isspace(static_cast<unsigned char>(x))) x = ' ';
    if (x == ' ' && (out.empty() || out.back() == ' ')) continue;
    out += x;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> w;
  std::istringstream is(s);
  for (std::string x; is >> x;) w.push_back(x);
  return w;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// How well annotation organ `organ` (normalised) fits the spec's `want`: 2 equal, 1 prefix or
// whole word, 0 no match.
int organ_match(const std::string& organ, const std::string& want) {
  if (organ == want) return 2;
  if (organ.compare(0, want.size(), want) == 0) return 1;
  const std::string padded = " " + organ + " ";
  if (padded.find(" " + want + " ") != std::string::npos) return 1;
  return 0;
}

std::string list_annotations(const std::vector<io::Annotation>& annotations) {
  std::map<std::string, int> seen;
  std::vector<std::string> order;
  for (const auto& a : annotations) {
    const std::string k = (a.organ.empty() ? "(no organ)" : a.organ) + " " + (a.plane.empty() ? "(no plane)" : a.plane);
    if (seen[k]++ == 0) order.push_back(k);
  }
  if (order.empty()) return "the session has no annotations";
  std::string s = "the annotations are: ";
  for (std::size_t i = 0; i < order.size(); ++i) {
    if (i) s += ", ";
    s += "'" + order[i] + "'";
    if (seen[order[i]] > 1) s += " (x" + std::to_string(seen[order[i]]) + ")";
  }
  return s;
}

// |F| at time t, linearly interpolated; NaN outside the stream.
double force_at(const io::WrenchStream& w, double t) {
  if (w.t.empty() || t < w.t.front() || t > w.t.back()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t after = static_cast<std::size_t>(std::upper_bound(w.t.begin(), w.t.end(), t) - w.t.begin());
  if (after == w.t.size()) return w.force.back().norm();
  const std::size_t before = after - 1;
  const double span = w.t[after] - w.t[before];
  const double a = span > 0 ? (t - w.t[before]) / span : 0.0;
  return ((1.0 - a) * w.force[before] + a * w.force[after]).norm();
}

const char* kind_name(ViewSpec::Kind k) {
  switch (k) {
    case ViewSpec::Kind::kAnnotation: return "annotation";
    case ViewSpec::Kind::kTime: return "time";
    case ViewSpec::Kind::kFrame: return "frame";
  }
  return "annotation";
}

// The nearest candidate of `second` to pose `p` (ties: the lowest index). Returns false if none.
bool nearest_candidate(const SessionFramePoses& second, const FramePose& p, double rho, std::size_t* best,
                       PoseDistance* dist) {
  bool found = false;
  for (std::size_t j = 0; j < second.frames.size(); ++j) {
    if (!second.candidate(j)) continue;
    const PoseDistance d = pose_distance(p, second.frames[j], rho);
    if (!found || d.metric_m < dist->metric_m) {
      found = true;
      *best = j;
      *dist = d;
    }
  }
  return found;
}

std::vector<cv::Mat> load_images(const io::Session& s, const std::string& path, const std::vector<std::size_t>& idx) {
  const auto& u = *s.ultrasound;
  std::vector<cv::Mat> out;
  if (!u.pixels.empty()) {
    for (std::size_t i : idx) {
      // The session owns the pixels; clone so the result outlives it.
      out.push_back(cv::Mat(u.height, u.width, CV_8UC1, const_cast<std::uint8_t*>(u.frame(i))).clone());
    }
    return out;
  }
  int w = 0, h = 0;
  auto frames = io::read_frames(path, idx, &w, &h);
  for (auto& f : frames) out.push_back(cv::Mat(h, w, CV_8UC1, f.data()).clone());
  return out;
}

nlohmann::json pose_json(const FramePose& p, const std::string& image) {
  nlohmann::json j = {{"image", image},
                      {"frame", p.frame},
                      {"t_s", p.t_s},
                      {"position_m", {p.position.x(), p.position.y(), p.position.z()}},
                      {"quaternion", {p.orientation.w(), p.orientation.x(), p.orientation.y(), p.orientation.z()}},
                      {"in_contact", p.in_contact}};
  if (p.force_N >= 0) j["force_N"] = p.force_N;
  return j;
}

nlohmann::json matrix_json(const std::vector<double>& m, std::size_t n) {
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t i = 0; i < n; ++i) rows.push_back(std::vector<double>(m.begin() + i * n, m.begin() + (i + 1) * n));
  return rows;
}

}  // namespace

ViewSpec parse_view_spec(const std::string& text) {
  ViewSpec v;
  v.text = text;
  const auto eq = text.find('=');
  if (eq != std::string::npos) {
    const std::string key = normalise_name(text.substr(0, eq));
    const std::string value = text.substr(eq + 1);
    std::size_t used = 0;
    if (key == "t") {
      v.kind = ViewSpec::Kind::kTime;
      try {
        v.t_s = std::stod(value, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != value.size() || !std::isfinite(v.t_s))
        throw UsageError("--at '" + text + "': t= needs a time in seconds (e.g. t=42.5)");
      return v;
    }
    if (key == "frame") {
      v.kind = ViewSpec::Kind::kFrame;
      unsigned long long f = 0;
      try {
        if (!value.empty() && value[0] != '-') f = std::stoull(value, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != value.size())
        throw UsageError("--at '" + text + "': frame= needs a frame index (e.g. frame=120)");
      v.frame = static_cast<std::size_t>(f);
      return v;
    }
    throw UsageError("--at '" + text + "': expected 'ORGAN PLANE', t=SECONDS or frame=INDEX");
  }
  const auto w = words(normalise_name(text));
  if (w.size() < 2) throw UsageError("--at '" + text + "': expected 'ORGAN PLANE' (e.g. 'pancreas transverse'), t=SECONDS or frame=INDEX");
  v.kind = ViewSpec::Kind::kAnnotation;
  v.plane = w.back();
  for (std::size_t i = 0; i + 1 < w.size(); ++i) v.organ += (i ? " " : "") + w[i];
  return v;
}

nlohmann::json SessionComparisonOptions::to_json() const {
  return {{"rotation_scale_m", rotation_scale_m}, {"contact_force_N", contact_force_N}, {"max_gap_s", max_gap_s}};
}

PoseDistance pose_distance(const FramePose& a, const FramePose& b, double rho) {
  PoseDistance d;
  d.position_m = (a.position - b.position).norm();
  const Eigen::Quaterniond r = a.orientation.conjugate() * b.orientation;
  d.angle_rad = 2.0 * std::atan2(r.vec().norm(), std::abs(r.w()));
  d.metric_m = std::sqrt(d.position_m * d.position_m + rho * d.angle_rad * rho * d.angle_rad);
  return d;
}

std::size_t SessionFramePoses::candidates() const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) n += candidate(i) ? 1 : 0;
  return n;
}

SessionFramePoses frame_poses(const io::Session& s, const std::string& path, const SessionComparisonOptions& o) {
  if (!s.ultrasound) throw InputError(path, "/streams/ultrasound: missing (compare-sessions needs the images)");
  if (!s.probe_pose) throw InputError(path, "/streams/probe_pose: missing (compare-sessions needs the probe pose)");
  const auto& u = *s.ultrasound;
  const auto& pp = *s.probe_pose;
  volume::PoseSamples samples;
  samples.t = pp.t;
  samples.position = pp.position;
  samples.orientation = pp.orientation;
  samples.valid = pp.status;
  // The image frame in the probe frame: image_to_probe's nearest rotation, and the image centre.
  const auto cal = volume::pose_samples_from_matrices({0.0}, {u.image_to_probe}, {1});
  const Eigen::Quaterniond q_image = cal.orientation[0];
  const Eigen::Vector4d centre((u.width - 1) * 0.5 * u.spacing_x_m, (u.height - 1) * 0.5 * u.spacing_y_m, 0.0, 1.0);
  const Eigen::Vector3d centre_in_probe = (u.image_to_probe * centre).head<3>();
  volume::PoseInterpolationOptions io;
  io.max_gap_s = o.max_gap_s;

  SessionFramePoses out;
  out.frames.resize(u.size());
  out.valid.assign(u.size(), false);
  for (std::size_t i = 0; i < u.size(); ++i) {
    FramePose& f = out.frames[i];
    f.frame = i;
    f.t_s = u.t[i];
    const auto ip = volume::interpolate_pose(samples, u.t[i], io);
    if (ip.status == volume::PoseStatus::kOk) {
      out.valid[i] = true;
      f.position = ip.position + ip.orientation * centre_in_probe;
      f.orientation = (ip.orientation * q_image).normalized();
    }
    if (s.wrench) {
      const double F = force_at(*s.wrench, u.t[i]);
      f.force_N = std::isfinite(F) ? F : 0.0;
      f.in_contact = std::isfinite(F) && F > o.contact_force_N;
    }
  }
  return out;
}

SessionComparison compare_sessions(const io::Session& first, const std::string& first_path,
                                   const io::Session& second, const std::string& second_path,
                                   const std::vector<ViewSpec>& views, const SessionComparisonOptions& o) {
  if (views.size() < 2)
    throw UsageError("at least 2 views are needed (--at, given " + std::to_string(views.size()) +
                     "): the normalisation is the distance between two different FIRST images");
  const SessionFramePoses fp = frame_poses(first, first_path, o);
  const SessionFramePoses sp = frame_poses(second, second_path, o);
  const std::size_t n = views.size();
  if (o.normalize_i >= 2 * n || o.normalize_j >= 2 * n || o.normalize_i == o.normalize_j)
    throw UsageError("--normalize-by " + std::to_string(o.normalize_i) + " " + std::to_string(o.normalize_j) +
                     ": two different image indices below " + std::to_string(2 * n) + " are needed");

  SessionComparison c;
  c.first_frames = fp.frames.size();
  c.second_frames = sp.frames.size();
  c.first_candidates = fp.candidates();
  c.second_candidates = sp.candidates();
  if (c.second_candidates == 0)
    throw InputError(second_path, "no frame with a valid pose" +
                                      std::string(second.wrench ? " and the probe in contact (|F| > " +
                                                                      fixed(o.contact_force_N, 1) + " N)" : "") +
                                      " (" + std::to_string(c.second_frames) + " frames)");
  const double rho = o.rotation_scale_m;

  for (const auto& spec : views) {
    ComparedView v;
    v.spec = spec;
    v.second_candidates = c.second_candidates;
    if (spec.kind == ViewSpec::Kind::kAnnotation) {
      // Annotations of FIRST with this plane and the best-fitting organ.
      int best = 0;
      for (const auto& a : first.annotations)
        if (normalise_name(a.plane) == spec.plane) best = std::max(best, organ_match(normalise_name(a.organ), spec.organ));
      std::vector<std::string> organs;
      if (best > 0)
        for (const auto& a : first.annotations)
          if (normalise_name(a.plane) == spec.plane && organ_match(normalise_name(a.organ), spec.organ) == best) {
            v.annotations.push_back(a);
            if (std::find(organs.begin(), organs.end(), a.organ) == organs.end()) organs.push_back(a.organ);
          }
      if (v.annotations.empty())
        throw InputError(first_path, "no annotation with organ '" + spec.organ + "' and plane '" + spec.plane +
                                         "' (--at '" + spec.text + "'); " + list_annotations(first.annotations));
      if (organs.size() > 1) {
        std::string l;
        for (const auto& x : organs) l += (l.empty() ? "'" : ", '") + x + "'";
        throw InputError(first_path, "--at '" + spec.text + "': organ '" + spec.organ + "' is ambiguous, it names " + l);
      }
      v.organ = organs[0];
      v.plane = v.annotations[0].plane;
      bool found = false;
      for (std::size_t i = 0; i < fp.frames.size(); ++i) {
        if (!fp.candidate(i)) continue;
        const double t = fp.frames[i].t_s;
        bool inside = false;
        for (const auto& a : v.annotations) inside = inside || (t >= a.t_start && t <= a.t_end);
        if (!inside) continue;
        ++v.first_candidates;
        for (std::size_t j = 0; j < sp.frames.size(); ++j) {
          if (!sp.candidate(j)) continue;
          // d >= |dp|: a pair already this far in position cannot be strictly closer.
          if (found && (fp.frames[i].position - sp.frames[j].position).squaredNorm() >=
                           v.distance.metric_m * v.distance.metric_m)
            continue;
          const PoseDistance d = pose_distance(fp.frames[i], sp.frames[j], rho);
          // Strictly smaller: ties keep the lowest FIRST index, then the lowest SECOND index.
          if (!found || d.metric_m < v.distance.metric_m) {
            found = true;
            v.first = fp.frames[i];
            v.second = sp.frames[j];
            v.distance = d;
          }
        }
      }
      if (!found)
        throw InputError(first_path, "--at '" + spec.text + "': no frame inside the annotation(s) of " + v.organ + " " +
                                         v.plane + " has a valid pose" +
                                         (first.wrench ? " and the probe in contact (|F| > " + fixed(o.contact_force_N, 1) + " N)"
                                                       : std::string()));
    } else {
      std::size_t i = 0;
      const auto& t = first.ultrasound->t;
      if (t.empty()) throw InputError(first_path, "/streams/ultrasound: no frames");
      if (spec.kind == ViewSpec::Kind::kFrame) {
        if (spec.frame >= t.size())
          throw InputError(first_path, "--at '" + spec.text + "': frame " + std::to_string(spec.frame) +
                                           " requested, the session has " + std::to_string(t.size()) + " frames");
        i = spec.frame;
      } else {
        if (spec.t_s < t.front() - o.max_gap_s || spec.t_s > t.back() + o.max_gap_s)
          throw InputError(first_path, "--at '" + spec.text + "': outside the frames' times (" + fixed(t.front(), 3) +
                                           " to " + fixed(t.back(), 3) + " s)");
        double best = std::numeric_limits<double>::infinity();
        for (std::size_t k = 0; k < t.size(); ++k)
          if (std::abs(t[k] - spec.t_s) < best) {
            best = std::abs(t[k] - spec.t_s);
            i = k;
          }
      }
      if (!fp.valid[i])
        throw InputError(first_path, "--at '" + spec.text + "': frame " + std::to_string(i) + " (t = " +
                                         fixed(t[i], 3) + " s) has no valid probe pose");
      if (!fp.frames[i].in_contact)
        log::warn(first_path, ": --at '", spec.text, "': frame ", i, " is not in contact (|F| = ",
                  fixed(fp.frames[i].force_N, 2), " N)");
      v.first = fp.frames[i];
      v.first_candidates = 1;
      std::size_t j = 0;
      nearest_candidate(sp, v.first, rho, &j, &v.distance);
      v.second = sp.frames[j];
    }
    c.views.push_back(std::move(v));
  }

  // Images F_1..F_n, S_1..S_n.
  std::vector<std::size_t> fi, si;
  for (const auto& v : c.views) {
    fi.push_back(v.first.frame);
    si.push_back(v.second.frame);
  }
  for (std::size_t k = 0; k < n; ++k) c.image_ids.push_back("F" + std::to_string(k + 1));
  for (std::size_t k = 0; k < n; ++k) c.image_ids.push_back("S" + std::to_string(k + 1));
  c.images = load_images(first, first_path, fi);
  auto more = load_images(second, second_path, si);
  c.images.insert(c.images.end(), more.begin(), more.end());
  image::DHasher hasher;
  for (const auto& m : c.images) c.hashes.push_back(hasher.hash(m));
  c.hamming = image::hamming_matrix(c.hashes);

  const std::size_t N = 2 * n;
  c.normalize_i = o.normalize_i;
  c.normalize_j = o.normalize_j;
  c.normalization_bits = c.hamming[o.normalize_i * N + o.normalize_j];
  if (c.normalization_bits == 0) {
    auto where = [&](std::size_t k) {
      const bool f = k < n;
      const auto& v = c.views[f ? k : k - n];
      return c.image_ids[k] + " (" + (f ? first_path : second_path) + " frame " +
             std::to_string(f ? v.first.frame : v.second.frame) + ")";
    };
    const std::string path = o.normalize_i < n ? first_path : second_path;
    throw InputError(path, "images " + where(o.normalize_i) + " and " + where(o.normalize_j) +
                               " have the same dHash: cannot normalise by a distance of 0 bits");
  }
  c.normalized.resize(N * N);
  for (std::size_t k = 0; k < N * N; ++k) c.normalized[k] = c.hamming[k] / static_cast<double>(c.normalization_bits);

  for (std::size_t i = 0; i < n; ++i) {
    ViewReduction r;
    r.matching = n + i;
    r.matching_bits = c.hamming[i * N + n + i];
    bool have = false;
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const int d = c.hamming[i * N + n + j];
      if (!have || d < r.opposite_bits) {
        have = true;
        r.opposite = n + j;
        r.opposite_bits = d;
      }
    }
    if (r.opposite_bits > 0)
      r.reduction_pct = 100.0 * (r.opposite_bits - r.matching_bits) / static_cast<double>(r.opposite_bits);
    const auto& v = c.views[i];
    if (v.spec.kind == ViewSpec::Kind::kAnnotation) {
      const std::string organ = normalise_name(v.organ), plane = normalise_name(v.plane);
      if (organ == "pancreas" && plane == "transverse") r.paper_pct = 72.7;
      if (organ == "liver" && plane == "sagittal") r.paper_pct = 66.7;
    }
    c.reductions.push_back(r);
  }
  return c;
}

nlohmann::json SessionComparison::to_json(const SessionComparisonOptions& o) const {
  const std::size_t n = views.size(), N = size();
  nlohmann::json j;
  j["metric"] = {
      {"definition",
       "d = sqrt(|p1 - p2|^2 + (rho * theta)^2): p the image centre (probe pose interpolated at the frame time, "
       "composed with image_to_probe), theta the rotation angle between the two image frames (rad), "
       "rho = rotation_scale_m"},
      {"rotation_scale_m", o.rotation_scale_m},
      {"contact_force_N", o.contact_force_N},
      {"max_gap_s", o.max_gap_s},
      {"annotation_views",
       "the pair (FIRST frame inside the view's annotations, SECOND frame) with the smallest d; ties: lowest FIRST "
       "frame, then lowest SECOND frame"},
      {"opposite",
       n == 2 ? "the other view's SECOND image" : "the nearest (Hamming) non-matching SECOND image"}};
  j["frames"] = {{"first", first_frames},
                 {"second", second_frames},
                 {"first_candidates", first_candidates},
                 {"second_candidates", second_candidates}};
  j["views"] = nlohmann::json::array();
  for (std::size_t k = 0; k < n; ++k) {
    const auto& v = views[k];
    nlohmann::json e = {{"label", v.spec.text},
                        {"kind", kind_name(v.spec.kind)},
                        {"first", pose_json(v.first, image_ids[k])},
                        {"second", pose_json(v.second, image_ids[n + k])},
                        {"pose_distance",
                         {{"position_m", v.distance.position_m},
                          {"angle_deg", v.distance.angle_rad * 180.0 / kPi},
                          {"metric_m", v.distance.metric_m}}},
                        {"candidates", {{"first", v.first_candidates}, {"second", v.second_candidates}}}};
    if (v.spec.kind == ViewSpec::Kind::kAnnotation) {
      e["organ"] = v.organ;
      e["plane"] = v.plane;
      e["annotations"] = nlohmann::json::array();
      for (const auto& a : v.annotations)
        e["annotations"].push_back({{"t_start_s", a.t_start}, {"t_end_s", a.t_end}, {"text", a.text}});
    }
    j["views"].push_back(std::move(e));
  }
  j["images"] = nlohmann::json::array();
  for (std::size_t k = 0; k < N; ++k) {
    const bool f = k < n;
    const auto& v = views[f ? k : k - n];
    j["images"].push_back({{"id", image_ids[k]},
                           {"session", f ? "first" : "second"},
                           {"view", f ? k : k - n},
                           {"frame", f ? v.first.frame : v.second.frame},
                           {"dhash", image::to_hex(hashes[k])}});
  }
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t i = 0; i < N; ++i) rows.push_back(std::vector<int>(hamming.begin() + i * N, hamming.begin() + (i + 1) * N));
  j["hamming"] = rows;
  j["normalization"] = {{"i", normalize_i},
                        {"j", normalize_j},
                        {"images", {image_ids[normalize_i], image_ids[normalize_j]}},
                        {"bits", normalization_bits}};
  j["normalized"] = matrix_json(normalized, N);
  j["reductions"] = nlohmann::json::array();
  for (std::size_t k = 0; k < n; ++k) {
    const auto& r = reductions[k];
    const double nb = static_cast<double>(normalization_bits);
    j["reductions"].push_back(
        {{"view", k},
         {"label", views[k].spec.text},
         {"matching", {{"image", image_ids[r.matching]}, {"bits", r.matching_bits}, {"normalized", r.matching_bits / nb}}},
         {"opposite", {{"image", image_ids[r.opposite]}, {"bits", r.opposite_bits}, {"normalized", r.opposite_bits / nb}}},
         {"reduction_pct", r.reduction_pct ? nlohmann::json(*r.reduction_pct) : nlohmann::json(nullptr)},
         {"paper_pct", r.paper_pct ? nlohmann::json(*r.paper_pct) : nlohmann::json(nullptr)},
         {"matching_closer", r.matching_closer()}});
  }
  return j;
}

std::string SessionComparison::summary() const {
  std::string s;
  const std::size_t n = views.size();
  for (std::size_t k = 0; k < n; ++k) {
    const auto& v = views[k];
    const auto& r = reductions[k];
    if (k) s += "; ";
    s += v.spec.text + ": frame " + std::to_string(v.first.frame) + " <-> " + std::to_string(v.second.frame) + " (" +
         fixed(v.distance.position_m * 1000.0, 1) + " mm, " + fixed(v.distance.angle_rad * 180.0 / kPi, 1) +
         " deg), " + std::to_string(r.matching_bits) + " vs " + std::to_string(r.opposite_bits) + " bits";
    if (r.reduction_pct) s += ", reduction " + fixed(*r.reduction_pct, 1) + " %";
    if (r.paper_pct) s += " (paper " + fixed(*r.paper_pct, 1) + " %)";
  }
  s += "; normalised by " + image_ids[normalize_i] + "-" + image_ids[normalize_j] + " = " +
       std::to_string(normalization_bits) + " bits";
  return s;
}

cv::Mat render_comparison(const SessionComparison& c, const std::string& first_name, const std::string& second_name) {
  const std::size_t n = c.views.size();
  const int cell_h = 300, pad = 16, label_h = 76;
  // Every image scaled to cell_h high (nearest-neighbour keeps speckle honest), width by aspect.
  std::vector<cv::Mat> shown;
  int cell_w = 0;
  for (const auto& m : c.images) {
    cv::Mat g;
    const double s = static_cast<double>(cell_h) / std::max(m.rows, 1);
    cv::resize(m, g, cv::Size(std::max(1, static_cast<int>(std::lround(m.cols * s))), cell_h), 0, 0,
               s >= 1.0 ? cv::INTER_NEAREST : cv::INTER_AREA);
    cv::Mat bgr;
    cv::cvtColor(g, bgr, cv::COLOR_GRAY2BGR);
    cell_w = std::max(cell_w, bgr.cols);
    shown.push_back(bgr);
  }
  const int row_h = 34 + label_h + cell_h;
  const int grid_w = static_cast<int>(n) * (cell_w + pad) + pad;
  const int grid_h = 50 + 2 * row_h + pad;

  std::vector<std::string> legend;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const bool f = k < n;
    const auto& v = c.views[f ? k : k - n];
    legend.push_back((f ? first_name : second_name) + " frame " + std::to_string(f ? v.first.frame : v.second.frame) +
                     " (" + v.spec.text + ")");
  }
  const std::string title = "normalised by d(" + c.image_ids[c.normalize_i] + ", " + c.image_ids[c.normalize_j] +
                            ") = " + std::to_string(c.normalization_bits) + " bits";
  const cv::Mat heat = image::render_heatmap(c.normalized, c.size(), legend, title, c.image_ids);

  const int footer_h = 30 + 26 * static_cast<int>(n);
  const int width = grid_w + heat.cols + pad;
  const int height = std::max(grid_h, 20 + heat.rows) + footer_h;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  const cv::Scalar black(0, 0, 0), grey(90, 90, 90);
  cv::putText(img, "Images at the most similar probe poses", {pad, 30}, font, 0.7, black, 2, cv::LINE_AA);
  for (int row = 0; row < 2; ++row) {
    const int y0 = 50 + row * row_h;
    cv::putText(img, (row == 0 ? "FIRST: " + first_name : "SECOND: " + second_name), {pad, y0 + 22}, font, 0.6,
                row == 0 ? cv::Scalar(160, 60, 0) : cv::Scalar(0, 90, 190), 2, cv::LINE_AA);
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t idx = row * n + k;
      const auto& v = c.views[k];
      const FramePose& p = row == 0 ? v.first : v.second;
      const int x0 = pad + static_cast<int>(k) * (cell_w + pad);
      const int ly = y0 + 34;
      cv::putText(img, c.image_ids[idx] + "  " + v.spec.text, {x0, ly + 18}, font, 0.55, black, 1, cv::LINE_AA);
      cv::putText(img, "frame " + std::to_string(p.frame) + ", t = " + fixed(p.t_s, 2) + " s", {x0, ly + 40}, font,
                  0.45, grey, 1, cv::LINE_AA);
      if (row == 1)
        cv::putText(img, "pose distance " + fixed(v.distance.position_m * 1000.0, 1) + " mm, " +
                    fixed(v.distance.angle_rad * 180.0 / kPi, 1) + " deg", {x0, ly + 60}, font, 0.45, grey, 1,
                    cv::LINE_AA);
      const cv::Mat& m = shown[idx];
      const int iy = ly + label_h - 6;
      m.copyTo(img(cv::Rect(x0 + (cell_w - m.cols) / 2, iy, m.cols, m.rows)));
      cv::rectangle(img, cv::Rect(x0 + (cell_w - m.cols) / 2 - 1, iy - 1, m.cols + 2, m.rows + 2),
                    row == 0 ? cv::Scalar(160, 60, 0) : cv::Scalar(0, 90, 190), 1);
    }
  }
  heat.copyTo(img(cv::Rect(grid_w, 20, heat.cols, heat.rows)));
  cv::putText(img, "dHash Hamming distances", {grid_w + 60, 30}, font, 0.7, black, 2, cv::LINE_AA);
  const int fy = std::max(grid_h, 20 + heat.rows) + 10;
  for (std::size_t k = 0; k < n; ++k) {
    const auto& r = c.reductions[k];
    std::string l = c.views[k].spec.text + ": d(" + c.image_ids[k] + ", " + c.image_ids[r.matching] + ") = " +
                    fixed(r.matching_bits / static_cast<double>(c.normalization_bits), 3) + ", d(" + c.image_ids[k] +
                    ", " + c.image_ids[r.opposite] + ") = " +
                    fixed(r.opposite_bits / static_cast<double>(c.normalization_bits), 3) + ": ";
    l += r.reduction_pct ? fixed(*r.reduction_pct, 1) + " % less to the matching image" : std::string("reduction undefined");
    if (r.paper_pct) l += " (paper " + fixed(*r.paper_pct, 1) + " %)";
    cv::putText(img, l, {pad, fy + 22 + 26 * static_cast<int>(k)}, font, 0.55,
                r.matching_closer() ? black : cv::Scalar(0, 0, 200), 1, cv::LINE_AA);
  }
  return img;
}

}  // namespace robus::scan
