#include "scan/trim.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <unordered_map>

#include "core/errors.h"
#include "image/dhash.h"
#include "io/json_schema.h"

namespace robus::scan {
namespace {

double min_jerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}

std::size_t nearest_index(const std::vector<double>& ts, double t) {
  auto it = std::lower_bound(ts.begin(), ts.end(), t);
  if (it == ts.end()) return ts.size() - 1;
  if (it == ts.begin()) return 0;
  const auto i = static_cast<std::size_t>(it - ts.begin());
  return (t - ts[i - 1] <= ts[i] - t) ? i - 1 : i;
}

double force_at(const io::WrenchStream& w, double t) {
  if (w.t.empty()) return 0.0;
  return w.force[nearest_index(w.t, t)].norm();
}

// The stream's sample period, at which the bridges are sampled: the median step between
// timestamps, unless that is under half the mean step. Host stamps of samples that arrive in
// bursts (a recording over a loaded link: F/T packets a few microseconds apart, then a pause) have
// a median step far below the device's period; sampled at that, a bridge of a few seconds held
// millions of wrench samples (3.9 M in a trimmed 10-minute recording of 0.6 M). The mean step over
// the recording is then the period.
double sample_period(const std::vector<double>& t, double fallback) {
  if (t.size() < 2) return fallback;
  std::vector<double> d;
  d.reserve(t.size() - 1);
  for (std::size_t i = 1; i < t.size(); ++i) d.push_back(t[i] - t[i - 1]);
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  const double median = d[d.size() / 2];
  const double mean = (t.back() - t.front()) / static_cast<double>(t.size() - 1);
  const double period = median >= 0.5 * mean ? median : mean;
  return period > 0 ? period : fallback;
}

// Kept in-contact poses, hashed on a grid of the position tolerance.
class PoseIndex {
 public:
  explicit PoseIndex(double cell) : cell_(cell) {}
  void add(const Eigen::Vector3d& p, std::size_t i) { cells_[key(cell_of(p))].push_back(i); }
  template <typename F>
  void near(const Eigen::Vector3d& p, F&& visit) const {
    const Eigen::Vector3i c = cell_of(p);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (std::size_t i : it->second) visit(i);
        }
  }

 private:
  Eigen::Vector3i cell_of(const Eigen::Vector3d& p) const {
    return {static_cast<int>(std::floor(p.x() / cell_)), static_cast<int>(std::floor(p.y() / cell_)),
            static_cast<int>(std::floor(p.z() / cell_))};
  }
  static std::int64_t key(const Eigen::Vector3i& c) {
    return (static_cast<std::int64_t>(c.x() & 0x1fffff) << 42) | (static_cast<std::int64_t>(c.y() & 0x1fffff) << 21) |
           static_cast<std::int64_t>(c.z() & 0x1fffff);
  }
  double cell_;
  std::unordered_map<std::int64_t, std::vector<std::size_t>> cells_;
};

struct Window {
  double a, b;
  std::size_t annotation;
};

}  // namespace

nlohmann::json TrimOptions::to_json() const {
  return {{"section_s", section_s}, {"contact_force_N", contact_force_N}, {"position_tolerance_m", position_tolerance_m},
          {"angle_tolerance_rad", angle_tolerance_rad}, {"dhash_threshold", dhash_threshold},
          {"redundant_fraction", redundant_fraction}, {"min_revisit_gap_s", min_revisit_gap_s},
          {"min_contact_fraction", min_contact_fraction}, {"fill_gap_s", fill_gap_s}, {"lift_height_m", lift_height_m},
          {"lift_duration_s", lift_duration_s}, {"travel_speed_m_s", travel_speed_m_s},
          {"travel_turn_rate_rad_s", travel_turn_rate_rad_s}};
}

double path_length(const io::PoseStream& p, const io::WrenchStream* w, double contact_force_N) {
  double d = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i) {
    if (!p.status[i] || !p.status[i - 1] || p.t[i] - p.t[i - 1] > 0.1) continue;
    if (w && (force_at(*w, p.t[i]) <= contact_force_N || force_at(*w, p.t[i - 1]) <= contact_force_N)) continue;
    d += (p.position[i] - p.position[i - 1]).norm();
  }
  return d;
}

double smoothed_path_length(const io::PoseStream& p, double bin_s) {
  if (p.size() == 0) return 0.0;
  double d = 0.0;
  const double t0 = p.t.front();
  long current = -1, previous = -2;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), last = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  auto close_bin = [&] {
    if (n == 0) return;
    const Eigen::Vector3d mean = sum / static_cast<double>(n);
    if (previous == current - 1) d += (mean - last).norm();
    last = mean;
    previous = current;
  };
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!p.status[i]) continue;
    const long bin = static_cast<long>(std::floor((p.t[i] - t0) / bin_s));
    if (bin != current) {
      close_bin();
      current = bin;
      sum.setZero();
      n = 0;
    }
    sum += p.position[i];
    ++n;
  }
  close_bin();
  return d;
}

std::vector<io::Annotation> read_annotations(const std::string& path) {
  const auto doc = io::read_json_file(path);
  io::validate_input_json(doc, "annotations", path);
  std::vector<io::Annotation> out;
  for (const auto& a : doc["annotations"]) {
    io::Annotation x;
    x.t_start = a["t_start"].get<double>();
    x.t_end = a["t_end"].get<double>();
    x.organ = a.value("organ", "");
    x.plane = a.value("plane", "");
    x.text = a.value("text", "");
    if (!(x.t_end >= x.t_start)) throw InputError(path, "annotation with t_end before t_start");
    out.push_back(x);
  }
  return out;
}

namespace {

// The streams trim-scan reads; `ultrasound` is null when the session has no usable frames, and then
// the pose test alone decides redundancy.
struct Streams {
  const io::PoseStream& pose;
  const io::WrenchStream& wrench;
  const io::UltrasoundStream* ultrasound;
};

// The images count when they are loaded or hashed (`hash_count` of them).
Streams checked_streams(const io::Session& s, std::size_t hash_count, const std::string& path) {
  if (!s.probe_pose || s.probe_pose->size() < 2)
    throw InputError(path, "/streams/probe_pose: missing (trim-scan needs it)");
  if (!s.wrench || s.wrench->size() < 2) throw InputError(path, "/streams/wrench: missing (trim-scan needs it)");
  const std::size_t frames = s.ultrasound ? s.ultrasound->size() : 0;
  if (hash_count && hash_count != frames)
    throw InputError(path, std::to_string(hash_count) + " frame hashes for " + std::to_string(frames) + " frames");
  const io::UltrasoundStream* u =
      frames && (hash_count || !s.ultrasound->pixels.empty()) ? &*s.ultrasound : nullptr;
  return {*s.probe_pose, *s.wrench, u};
}

std::vector<io::Annotation> areas_of_interest(const io::Session& s, const std::vector<io::Annotation>& given,
                                              const std::string& path) {
  std::vector<io::Annotation> areas;
  for (const auto& a : given.empty() ? s.annotations : given)
    if (a.t_end > a.t_start) areas.push_back(a);
  std::sort(areas.begin(), areas.end(), [](const auto& x, const auto& y) { return x.t_start < y.t_start; });
  if (areas.empty()) throw InputError(path, "no annotated areas of interest (annotations with t_end > t_start)");
  return areas;
}

struct TimeSpan {
  double t0, t1;
};

// The whole recording, over every stream (the wrench may run past the pose track).
TimeSpan recorded_span(const Streams& in) {
  double t0 = std::min(in.pose.t.front(), in.wrench.t.front()), t1 = std::max(in.pose.t.back(), in.wrench.t.back());
  if (in.ultrasound) t0 = std::min(t0, in.ultrasound->t.front()), t1 = std::max(t1, in.ultrasound->t.back());
  return {t0, t1};
}

// dHash of every loaded frame (the 9x8 Lanczos reduction is cheap next to reading the frames).
std::vector<image::Hash64> frame_hashes(const io::UltrasoundStream* u) {
  std::vector<image::Hash64> hashes;
  if (!u || u->pixels.empty()) return hashes;
  image::DHasher hasher;
  hashes.reserve(u->size());
  for (std::size_t i = 0; i < u->size(); ++i) {
    cv::Mat m(u->height, u->width, CV_8UC1, const_cast<std::uint8_t*>(u->frame(i)));
    hashes.push_back(hasher.hash(m));
  }
  return hashes;
}

// Transitions: everything outside the areas.
std::vector<Section> transitions(const std::vector<io::Annotation>& areas, const TimeSpan& span) {
  std::vector<Section> out;
  double cursor = span.t0;
  for (const auto& a : areas) {
    if (a.t_start > cursor + 1e-9)
      out.push_back({cursor, a.t_start, -1, "transition", "", "", "not in an annotated area of interest"});
    cursor = std::max(cursor, a.t_end);
  }
  if (span.t1 > cursor + 1e-9)
    out.push_back({cursor, span.t1, -1, "transition", "", "", "not in an annotated area of interest"});
  return out;
}

// Sections of the areas (overlapping annotations: the later one starts where the earlier ended).
std::vector<Window> section_windows(const std::vector<io::Annotation>& areas, double section_s) {
  std::vector<Window> windows;
  double covered_until = -1e300;
  for (std::size_t k = 0; k < areas.size(); ++k) {
    const double a0 = std::max(areas[k].t_start, covered_until), a1 = areas[k].t_end;
    if (a1 <= a0) continue;
    const int n = std::max(1, static_cast<int>(std::round((a1 - a0) / section_s)));
    for (int i = 0; i < n; ++i) windows.push_back({a0 + (a1 - a0) * i / n, a0 + (a1 - a0) * (i + 1) / n, k});
    covered_until = a1;
  }
  return windows;
}

bool in_contact(const Streams& in, std::size_t i, double contact_force_N) {
  return in.pose.status[i] && force_at(in.wrench, in.pose.t[i]) > contact_force_N;
}

// |q1.q2| = cos(angle / 2)
double cos_half_tolerance(const TrimOptions& o) { return std::cos(o.angle_tolerance_rad / 2.0); }

struct WindowSamples {
  std::vector<std::size_t> contact;  // pose samples of the window with the probe on the skin
  std::size_t total = 0;             // all pose samples of the window
};

WindowSamples window_samples(const Streams& in, const Window& w, double contact_force_N) {
  const io::PoseStream& P = in.pose;
  const auto first = static_cast<std::size_t>(std::lower_bound(P.t.begin(), P.t.end(), w.a) - P.t.begin());
  const auto last = static_cast<std::size_t>(std::lower_bound(P.t.begin(), P.t.end(), w.b) - P.t.begin());
  WindowSamples out;
  for (std::size_t i = first; i < last; ++i)
    if (in_contact(in, i, contact_force_N)) out.contact.push_back(i);
  out.total = last > first ? last - first : 0;
  return out;
}

struct Revisits {
  std::size_t count = 0;     // contact poses that re-visit a kept pose (with alike images)
  double best_t = -1;        // the kept time of the last such re-visit
  double sum_d = 0;          // over the re-visits: distance to the kept pose
  double sum_h = 0;          // over every pose match, images alike or not: dHash distance
  std::size_t n_h = 0;
};

Revisits count_revisits(const Streams& in, const std::vector<image::Hash64>& hashes,
                        const std::vector<std::size_t>& contact, const PoseIndex& index, const TrimOptions& o) {
  const io::PoseStream& P = in.pose;
  const double cos_tol = cos_half_tolerance(o);
  Revisits r;
  for (std::size_t i : contact) {
    const Eigen::Vector3d& p = P.position[i];
    const Eigen::Quaterniond& q = P.orientation[i];
    std::size_t match = SIZE_MAX;
    double match_d = 1e300;
    index.near(p, [&](std::size_t j) {
      if (P.t[j] > P.t[i] - o.min_revisit_gap_s) return;
      const double d = (P.position[j] - p).norm();
      if (d > o.position_tolerance_m || std::abs(P.orientation[j].dot(q)) < cos_tol) return;
      if (d < match_d) match = j, match_d = d;
    });
    if (match == SIZE_MAX) continue;
    if (in.ultrasound) {
      const std::size_t fi = nearest_index(in.ultrasound->t, P.t[i]), fj = nearest_index(in.ultrasound->t, P.t[match]);
      const int h = __builtin_popcountll(hashes[fi] ^ hashes[fj]);
      r.sum_h += h;
      ++r.n_h;
      if (h > o.dhash_threshold) continue;
    }
    ++r.count;
    r.best_t = P.t[match];
    r.sum_d += match_d;
  }
  return r;
}

// The verdict on one window: "no_contact", "redundant" or "scan" (a new view, to keep).
Section judge_window(const Streams& in, const std::vector<image::Hash64>& hashes, const Window& w,
                     const io::Annotation& area, const WindowSamples& samples, const PoseIndex& index,
                     const TrimOptions& o) {
  Section sec{w.a, w.b, -1, "", area.organ, area.plane, "", -1, 0, -1};
  const auto& contact = samples.contact;
  const std::size_t total = samples.total;
  if (total == 0 || contact.size() < o.min_contact_fraction * static_cast<double>(total)) {
    sec.kind = "no_contact";
    sec.reason = "the probe was on the skin for " + std::to_string(total ? 100 * contact.size() / total : 0) +
                 "% of the section";
    return sec;
  }
  const Revisits rv = count_revisits(in, hashes, contact, index, o);
  const double fraction = static_cast<double>(rv.count) / static_cast<double>(contact.size());
  if (fraction >= o.redundant_fraction) {
    sec.kind = "redundant";
    sec.matched_t_s = rv.best_t;
    sec.matched_distance_m = rv.sum_d / static_cast<double>(std::max<std::size_t>(1, rv.count));
    sec.matched_dhash = rv.n_h ? rv.sum_h / static_cast<double>(rv.n_h) : -1.0;
    char buf[256];
    std::snprintf(buf, sizeof buf, "re-images %s already kept near t = %.1f s: %.0f%% of its poses within %.1f mm%s",
                  area.organ.empty() ? "an area" : area.organ.c_str(), rv.best_t, 100 * fraction,
                  sec.matched_distance_m * 1000, in.ultrasound ? " with similar images" : "");
    sec.reason = buf;
    return sec;
  }
  sec.kind = "scan";
  sec.reason = "new view of " + (area.organ.empty() ? std::string("the area") : area.organ);
  return sec;
}

// The windows judged in time order, each against the poses kept before it.
struct Verdicts {
  std::vector<Section> judged;
  std::vector<char> keep;
  PoseIndex index;                 // the kept in-contact poses
  std::vector<bool> kept_sample;   // per pose sample: in the index
};

Verdicts judge_windows(const Streams& in, const std::vector<image::Hash64>& hashes, const std::vector<Window>& windows,
                       const std::vector<io::Annotation>& areas, const TrimOptions& o) {
  Verdicts v{std::vector<Section>(windows.size()), std::vector<char>(windows.size(), 0),
             PoseIndex(o.position_tolerance_m), std::vector<bool>(in.pose.size(), false)};
  for (std::size_t wi = 0; wi < windows.size(); ++wi) {
    const WindowSamples samples = window_samples(in, windows[wi], o.contact_force_N);
    v.judged[wi] = judge_window(in, hashes, windows[wi], areas[windows[wi].annotation], samples, v.index, o);
    if (v.judged[wi].kind != "scan") continue;
    v.keep[wi] = 1;
    for (std::size_t i : samples.contact) {
      v.index.add(in.pose.position[i], i);
      v.kept_sample[i] = true;
    }
  }
  return v;
}

// Short redundant runs inside an area, between kept sections: keep them rather than bridge.
void fill_short_gaps(const std::vector<Window>& windows, double fill_gap_s, Verdicts& v) {
  auto& keep = v.keep;
  auto& judged = v.judged;
  for (std::size_t i = 0; i < windows.size();) {
    if (keep[i] || judged[i].kind != "redundant") {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j < windows.size() && !keep[j] && judged[j].kind == "redundant" &&
           windows[j].annotation == windows[i].annotation)
      ++j;
    const bool between = i > 0 && keep[i - 1] && windows[i - 1].annotation == windows[i].annotation &&
                         j < windows.size() && keep[j] && windows[j].annotation == windows[i].annotation;
    if (between && windows[j - 1].b - windows[i].a <= fill_gap_s + 1e-9) {
      for (std::size_t k = i; k < j; ++k) {
        keep[k] = 1;
        judged[k].kind = "scan";
        judged[k].reason = "joins two kept sections (shorter than a lift-off bridge)";
        judged[k].matched_t_s = -1;
      }
    }
    i = j;
  }
}

// A time-continuous stretch of kept windows, replayed as recorded.
struct Segment {
  double a, b;
  std::size_t annotation;
};

// Merge consecutive windows of the same verdict (and area) into sections: the kept ones into
// `kept` and into the returned segments, the others into `removed` (which holds the transitions).
std::vector<Segment> merge_windows(const std::vector<Window>& windows, const Verdicts& v, std::vector<Section>& kept,
                                   std::vector<Section>& removed, const std::string& path) {
  std::vector<Segment> segments;
  for (std::size_t wi = 0; wi < windows.size(); ++wi) {
    const Section& sec = v.judged[wi];
    if (v.keep[wi]) {
      if (!segments.empty() && std::abs(segments.back().b - windows[wi].a) < 1e-9) segments.back().b = windows[wi].b;
      else segments.push_back({windows[wi].a, windows[wi].b, windows[wi].annotation});
      if (!kept.empty() && std::abs(kept.back().t_end_s - sec.t_start_s) < 1e-9 && kept.back().organ == sec.organ)
        kept.back().t_end_s = sec.t_end_s;
      else kept.push_back(sec);
    } else {
      if (!removed.empty() && removed.back().kind == sec.kind && removed.back().organ == sec.organ &&
          std::abs(removed.back().t_end_s - sec.t_start_s) < 1e-9)
        removed.back().t_end_s = sec.t_end_s;
      else removed.push_back(sec);
    }
  }
  std::sort(removed.begin(), removed.end(), [](const auto& x, const auto& y) { return x.t_start_s < y.t_start_s; });
  if (segments.empty())
    throw InputError(path, "nothing left to keep: every annotated section is redundant or out of contact");
  return segments;
}

// The trimmed session's streams, empty, with the recorded streams' frames and image geometry.
void init_trimmed_streams(const Streams& in, io::Session& out) {
  out.probe_pose = io::PoseStream{};
  out.probe_pose->frame = in.pose.frame;
  out.probe_pose->body = in.pose.body;
  out.wrench = io::WrenchStream{};
  out.wrench->frame = in.wrench.frame;
  if (in.ultrasound) {
    const io::UltrasoundStream& U = *in.ultrasound;
    out.ultrasound = io::UltrasoundStream{};
    auto& u = *out.ultrasound;
    u.width = U.width;
    u.height = U.height;
    u.spacing_x_m = U.spacing_x_m;
    u.spacing_y_m = U.spacing_y_m;
    u.image_to_probe = U.image_to_probe;
  }
}

// The first (or, `from_end`, last) valid pose sample in [a, b); SIZE_MAX when there is none.
std::size_t first_valid(const io::PoseStream& P, double a, double b, bool from_end) {
  const auto lo = static_cast<std::size_t>(std::lower_bound(P.t.begin(), P.t.end(), a) - P.t.begin());
  const auto hi = static_cast<std::size_t>(std::lower_bound(P.t.begin(), P.t.end(), b) - P.t.begin());
  if (from_end) {
    for (std::size_t i = hi; i > lo; --i)
      if (P.status[i - 1]) return i - 1;
  } else {
    for (std::size_t i = lo; i < hi; ++i)
      if (P.status[i]) return i;
  }
  return SIZE_MAX;
}

// Force at a segment's end: the mean of its last/first 50 ms (the sensor noise averaged out).
void mean_wrench(const io::WrenchStream& W, double a, double b, Eigen::Vector3d& f, Eigen::Vector3d& tau) {
  const auto lo = static_cast<std::size_t>(std::lower_bound(W.t.begin(), W.t.end(), a) - W.t.begin());
  const auto hi = static_cast<std::size_t>(std::lower_bound(W.t.begin(), W.t.end(), b) - W.t.begin());
  f.setZero();
  tau.setZero();
  if (hi <= lo) return;
  for (std::size_t i = lo; i < hi; ++i) f += W.force[i], tau += W.torque[i];
  f /= static_cast<double>(hi - lo);
  tau /= static_cast<double>(hi - lo);
}

// The planned move between two kept segments: from the end pose `pe` of one, lift-off, an arc
// through the air, the approach to the start pose `ps` of the next.
struct Bridge {
  Eigen::Vector3d pe, ps;
  Eigen::Quaterniond qe, qs;
  Eigen::Vector3d fe, te, fs, ts;  // the wrench at either end, ramped to zero in the air and back
  Eigen::Vector3d up_e, up_s;      // the lift-off at either end
  Eigen::Vector3d from, to, rise;  // the arc: the lifted points, the direction its middle rises to
  double bulge = 0.0, travel = 0.0;
  double lift = 0.0, air = 0.0, duration = 0.0;  // lift-off (and approach) time, time in the air, total

  Eigen::Vector3d arc(double s) const { return from + s * (to - from) + rise * (bulge * 4.0 * s * (1.0 - s)); }
  // At `u` s into the bridge: the pose, the share of the end wrench and which end it is from.
  void pose_at(double u, Eigen::Vector3d& p, Eigen::Quaterniond& q, double& wscale, bool& end_side) const {
    const double L = lift, td = air;
    if (u < L) {
      const double s = min_jerk(u / L);
      p = pe + s * up_e, q = qe, wscale = 1.0 - s, end_side = true;
    } else if (u < L + td) {
      const double s = min_jerk((u - L) / td);
      p = arc(s), q = qe.slerp(s, qs), wscale = 0.0, end_side = true;
    } else {
      const double s = min_jerk((u - L - td) / L);
      p = (ps + up_s) - s * up_s, q = qs, wscale = s, end_side = false;
    }
  }
};

// Off the skin along the probe's z (the face normal, pointing away from the tissue). The force is
// not used for the direction (sliding friction tilts it), only to catch a probe frame whose z points
// into the tissue: then against the force.
Eigen::Vector3d lift_direction(const Eigen::Vector3d& f, const Eigen::Quaterniond& q, const TrimOptions& o) {
  const Eigen::Vector3d z = q * Eigen::Vector3d::UnitZ();
  if (f.norm() > o.contact_force_N && z.dot(f) > 0.0) return -f.normalized() * o.lift_height_m;
  return z * o.lift_height_m;
}

// Empty when either segment has no valid pose to start or end the bridge at.
std::optional<Bridge> plan_bridge(const Streams& in, const Segment& prev, const Segment& next, const TrimOptions& o) {
  const io::PoseStream& P = in.pose;
  const std::size_t ie = first_valid(P, prev.a, prev.b, true), is = first_valid(P, next.a, next.b, false);
  if (ie == SIZE_MAX || is == SIZE_MAX) return std::nullopt;
  Bridge b;
  b.pe = P.position[ie], b.ps = P.position[is];
  b.qe = P.orientation[ie], b.qs = P.orientation[is];
  mean_wrench(in.wrench, prev.b - 0.05, prev.b, b.fe, b.te);
  mean_wrench(in.wrench, next.a, next.a + 0.05, b.fs, b.ts);
  b.up_e = lift_direction(b.fe, b.qe, o), b.up_s = lift_direction(b.fs, b.qs, o);
  // Through the air on an arc: a straight chord between two lifted points on a convex body (flank
  // to flank) would cut through it, so the middle rises by half the chord along the mean lift direction.
  b.from = b.pe + b.up_e, b.to = b.ps + b.up_s;
  b.rise = b.up_e + b.up_s;
  b.rise = b.rise.norm() > 1e-6 ? b.rise.normalized() : b.up_e.normalized();
  b.bulge = 0.5 * (b.to - b.from).norm();
  for (int k = 1; k <= 64; ++k) b.travel += (b.arc(k / 64.0) - b.arc((k - 1) / 64.0)).norm();
  // A min-jerk profile peaks at 1.875 x the mean rate: keep the turn's peak under the limit.
  const double turn = b.qe.angularDistance(b.qs);
  b.air = std::max({o.lift_duration_s, b.travel / o.travel_speed_m_s, 1.875 * turn / o.travel_turn_rate_rad_s});
  b.lift = o.lift_duration_s;
  b.duration = 2 * b.lift + b.air;
  return b;
}

// The bridge's samples from `T` on, at the recording's rates; samples not after the last one are
// dropped, so the streams stay strictly increasing.
void append_bridge_samples(const Bridge& b, double T, double pose_dt, double wrench_dt, io::Session& out) {
  const double D = b.duration;
  for (double u = 0.0; u < D - 1e-9; u += pose_dt) {
    Eigen::Vector3d p;
    Eigen::Quaterniond q;
    double sc;
    bool e;
    b.pose_at(u, p, q, sc, e);
    if (!out.probe_pose->t.empty() && T + u <= out.probe_pose->t.back()) continue;
    out.probe_pose->t.push_back(T + u);
    out.probe_pose->position.push_back(p);
    out.probe_pose->orientation.push_back(q.normalized());
    out.probe_pose->status.push_back(1);
  }
  for (double u = 0.0; u < D - 1e-9; u += wrench_dt) {
    Eigen::Vector3d p;
    Eigen::Quaterniond q;
    double sc;
    bool e;
    b.pose_at(u, p, q, sc, e);
    if (!out.wrench->t.empty() && T + u <= out.wrench->t.back()) continue;
    out.wrench->t.push_back(T + u);
    out.wrench->force.push_back(sc * (e ? b.fe : b.fs));
    out.wrench->torque.push_back(sc * (e ? b.te : b.ts));
  }
}

// The bridge from `prev` to `next` into the trimmed session at `T`, which it advances.
void add_bridge(const Bridge& b, const Segment& prev, const Segment& next, double pose_dt, double wrench_dt,
                const TrimOptions& o, double& T, TrimResult& r) {
  Section sec{prev.b, next.a, T, "bridge", "", "", "", -1, 0, -1};
  char buf[200];
  std::snprintf(buf, sizeof buf, "lift-off %.0f mm, %.0f mm through the air, approach (%.1f s)", o.lift_height_m * 1000,
                b.travel * 1000, b.duration);
  sec.reason = buf;
  append_bridge_samples(b, T, pose_dt, wrench_dt, r.trimmed);
  r.bridge_distance_m += 2 * o.lift_height_m + b.travel;
  r.trimmed.annotations.push_back({T, T + b.duration, "", "bridge", "bridge: " + sec.reason});
  T += b.duration;
  sec.reason = "bridge: " + sec.reason;
  r.bridges.push_back(sec);
}

// The segment's recorded samples, shifted by `shift`.
void append_segment_samples(const Streams& in, const Segment& g, double shift, io::Session& out,
                            std::vector<std::size_t>& frame_sources) {
  const io::PoseStream& P = in.pose;
  const io::WrenchStream& W = in.wrench;
  for (std::size_t i = 0; i < P.size(); ++i) {
    if (P.t[i] < g.a || P.t[i] >= g.b) continue;
    if (!out.probe_pose->t.empty() && P.t[i] + shift <= out.probe_pose->t.back()) continue;
    out.probe_pose->t.push_back(P.t[i] + shift);
    out.probe_pose->position.push_back(P.position[i]);
    out.probe_pose->orientation.push_back(P.orientation[i]);
    out.probe_pose->status.push_back(P.status[i]);
  }
  for (std::size_t i = 0; i < W.size(); ++i) {
    if (W.t[i] < g.a || W.t[i] >= g.b) continue;
    if (!out.wrench->t.empty() && W.t[i] + shift <= out.wrench->t.back()) continue;
    out.wrench->t.push_back(W.t[i] + shift);
    out.wrench->force.push_back(W.force[i]);
    out.wrench->torque.push_back(W.torque[i]);
  }
  if (in.ultrasound) {
    const io::UltrasoundStream& U = *in.ultrasound;
    const std::size_t px = static_cast<std::size_t>(U.width) * static_cast<std::size_t>(U.height);
    for (std::size_t i = 0; i < U.size(); ++i) {
      if (U.t[i] < g.a || U.t[i] >= g.b) continue;
      out.ultrasound->t.push_back(U.t[i] + shift);
      frame_sources.push_back(i);
      if (!U.pixels.empty()) out.ultrasound->pixels.insert(out.ultrasound->pixels.end(), U.frame(i), U.frame(i) + px);
    }
  }
}

double segment_smoothed_length(const io::PoseStream& P, const Segment& g) {
  io::PoseStream part;
  for (std::size_t i = 0; i < P.size(); ++i) {
    if (P.t[i] < g.a || P.t[i] >= g.b) continue;
    part.t.push_back(P.t[i]);
    part.position.push_back(P.position[i]);
    part.orientation.push_back(P.orientation[i]);
    part.status.push_back(P.status[i]);
  }
  return smoothed_path_length(part);
}

// The kept segment into the trimmed session at `T`, which it advances.
void add_segment(const Streams& in, const Segment& g, const io::Annotation& area, double& T, TrimResult& r) {
  append_segment_samples(in, g, T - g.a, r.trimmed, r.frame_sources);
  r.scan_distance_smoothed_m += segment_smoothed_length(in.pose, g);
  r.trimmed.annotations.push_back({T, T + (g.b - g.a), area.organ, area.plane, area.text});
  for (auto& kept : r.kept)
    if (kept.t_start_s >= g.a - 1e-9 && kept.t_end_s <= g.b + 1e-9) kept.trimmed_t_start_s = T + (kept.t_start_s - g.a);
  r.scan_time_s += g.b - g.a;
  T += g.b - g.a;
}

// The kept segments, joined by bridges, as the trimmed session's streams and annotations; returns its length.
double build_trimmed_session(const Streams& in, const std::vector<Segment>& segments,
                             const std::vector<io::Annotation>& areas, const TrimOptions& o, TrimResult& r) {
  init_trimmed_streams(in, r.trimmed);
  const double pose_dt = sample_period(in.pose.t, 1.0 / 120.0), wrench_dt = sample_period(in.wrench.t, 1e-3);
  double T = 0.0;
  for (std::size_t k = 0; k < segments.size(); ++k) {
    if (k > 0)
      if (const auto b = plan_bridge(in, segments[k - 1], segments[k], o))
        add_bridge(*b, segments[k - 1], segments[k], pose_dt, wrench_dt, o, T, r);
    add_segment(in, segments[k], areas[segments[k].annotation], T, r);
  }
  return T;
}

// Coverage of an annotated area by the kept poses.
OrganCoverage area_coverage(const Streams& in, const io::Annotation& a, const std::vector<Segment>& segments,
                            const Verdicts& v, const TrimOptions& o) {
  const io::PoseStream& P = in.pose;
  const double cos_tol = cos_half_tolerance(o);
  OrganCoverage c{a.organ, a.plane, a.t_start, a.t_end, 0.0, 0.0};
  for (const auto& g : segments) c.kept_time_s += std::max(0.0, std::min(g.b, a.t_end) - std::max(g.a, a.t_start));
  std::size_t n = 0, covered = 0;
  for (std::size_t i = 0; i < P.size(); ++i) {
    if (P.t[i] < a.t_start || P.t[i] >= a.t_end || !in_contact(in, i, o.contact_force_N)) continue;
    ++n;
    bool hit = v.kept_sample[i];
    if (!hit)
      v.index.near(P.position[i], [&](std::size_t j) {
        if (!hit && (P.position[j] - P.position[i]).norm() <= o.position_tolerance_m &&
            std::abs(P.orientation[j].dot(P.orientation[i])) >= cos_tol)
          hit = true;
      });
    covered += hit;
  }
  c.covered_fraction = n ? static_cast<double>(covered) / static_cast<double>(n) : 0.0;
  return c;
}

// The trimmed session's "trim" metadata: its segments (scan and bridge) in time order, and the options.
nlohmann::json trim_metadata(const TrimResult& r, const TrimOptions& o, double T) {
  nlohmann::json segs = nlohmann::json::array();
  for (const auto& k : r.kept)
    segs.push_back({{"kind", "scan"},
                    {"t_start_s", k.trimmed_t_start_s},
                    {"t_end_s", k.trimmed_t_start_s + (k.t_end_s - k.t_start_s)},
                    {"source_t_start_s", k.t_start_s},
                    {"source_t_end_s", k.t_end_s},
                    {"organ", k.organ}});
  for (const auto& b : r.bridges)
    segs.push_back({{"kind", "bridge"},
                    {"t_start_s", b.trimmed_t_start_s},
                    {"t_end_s", b.trimmed_t_start_s + 0.0},
                    {"source_t_start_s", b.t_start_s},
                    {"source_t_end_s", b.t_end_s},
                    {"description", b.reason}});
  std::sort(segs.begin(), segs.end(), [](const nlohmann::json& x, const nlohmann::json& y) {
    return x["t_start_s"].get<double>() < y["t_start_s"].get<double>();
  });
  // Bridge ends: the start of the next segment.
  for (std::size_t i = 0; i < segs.size(); ++i)
    if (segs[i]["kind"] == "bridge")
      segs[i]["t_end_s"] = i + 1 < segs.size() ? segs[i + 1]["t_start_s"].get<double>() : T;
  return {{"segments", segs},
          {"options", o.to_json()},
          {"note",
           "bridges (kind 'bridge', annotations with plane 'bridge') are planned lift-off / air / "
           "approach moves, not recorded data: no images, force ramped to zero and back"}};
}

}  // namespace

TrimResult trim_scan(const io::Session& s, const std::vector<io::Annotation>& given, const TrimOptions& o,
                     const std::string& path, const std::vector<image::Hash64>& given_hashes) {
  const Streams in = checked_streams(s, given_hashes.size(), path);
  const std::vector<io::Annotation> areas = areas_of_interest(s, given, path);

  TrimResult r;
  const TimeSpan span = recorded_span(in);
  r.full_time_s = span.t1 - span.t0;
  r.full_distance_m = path_length(in.pose);
  r.full_contact_distance_m = path_length(in.pose, &in.wrench, o.contact_force_N);

  const std::vector<image::Hash64> hashes = given_hashes.empty() ? frame_hashes(in.ultrasound) : given_hashes;
  r.removed = transitions(areas, span);
  const std::vector<Window> windows = section_windows(areas, o.section_s);
  Verdicts verdicts = judge_windows(in, hashes, windows, areas, o);
  fill_short_gaps(windows, o.fill_gap_s, verdicts);
  const std::vector<Segment> segments = merge_windows(windows, verdicts, r.kept, r.removed, path);

  const double T = build_trimmed_session(in, segments, areas, o, r);
  r.trimmed_time_s = T;
  r.trimmed_distance_m = path_length(*r.trimmed.probe_pose);
  r.trimmed_contact_distance_m = path_length(*r.trimmed.probe_pose, &*r.trimmed.wrench, o.contact_force_N);
  r.full_distance_smoothed_m = smoothed_path_length(in.pose);
  r.trimmed_distance_smoothed_m = smoothed_path_length(*r.trimmed.probe_pose);

  for (const auto& a : areas) r.coverage.push_back(area_coverage(in, a, segments, verdicts, o));
  r.trimmed.metadata = s.metadata;
  r.trimmed.metadata["trim"] = trim_metadata(r, o, T);
  return r;
}

nlohmann::json TrimResult::report() const {
  auto pct = [](double full, double part) { return full > 0 ? 100.0 * (full - part) / full : 0.0; };
  auto sec = [](const Section& s) {
    nlohmann::json j = {{"t_start_s", s.t_start_s}, {"t_end_s", s.t_end_s}, {"duration_s", s.t_end_s - s.t_start_s},
                        {"kind", s.kind}, {"organ", s.organ}, {"plane", s.plane}, {"reason", s.reason}};
    if (s.trimmed_t_start_s >= 0) j["trimmed_t_start_s"] = s.trimmed_t_start_s;
    if (s.matched_t_s >= 0) {
      j["matched_t_s"] = s.matched_t_s;
      j["matched_distance_m"] = s.matched_distance_m;
      if (s.matched_dhash >= 0) j["matched_dhash_mean"] = s.matched_dhash;
    }
    return j;
  };
  nlohmann::json j;
  j["full_time_s"] = full_time_s;
  j["trimmed_time_s"] = trimmed_time_s;
  j["time_reduction_pct"] = pct(full_time_s, trimmed_time_s);
  j["scan_time_s"] = scan_time_s;
  j["full_distance_m"] = full_distance_m;
  j["trimmed_distance_m"] = trimmed_distance_m;
  j["distance_reduction_pct"] = pct(full_distance_m, trimmed_distance_m);
  j["full_distance_smoothed_m"] = full_distance_smoothed_m;
  j["trimmed_distance_smoothed_m"] = trimmed_distance_smoothed_m;
  j["distance_smoothed_reduction_pct"] = pct(full_distance_smoothed_m, trimmed_distance_smoothed_m);
  j["scan_distance_smoothed_m"] = scan_distance_smoothed_m;
  j["bridge_distance_m"] = bridge_distance_m;
  j["full_contact_distance_m"] = full_contact_distance_m;
  j["trimmed_contact_distance_m"] = trimmed_contact_distance_m;
  j["kept"] = nlohmann::json::array();
  for (const auto& s : kept) j["kept"].push_back(sec(s));
  j["removed"] = nlohmann::json::array();
  for (const auto& s : removed) j["removed"].push_back(sec(s));
  j["bridges"] = nlohmann::json::array();
  for (const auto& s : bridges) j["bridges"].push_back(sec(s));
  j["coverage"] = nlohmann::json::array();
  for (const auto& c : coverage)
    j["coverage"].push_back({{"organ", c.organ}, {"plane", c.plane}, {"t_start_s", c.t_start_s}, {"t_end_s", c.t_end_s},
                             {"kept_time_s", c.kept_time_s}, {"covered_fraction", c.covered_fraction}});
  return j;
}

}  // namespace robus::scan
