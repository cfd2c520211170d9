#include "scan/trim.h"

#include <algorithm>
#include <cmath>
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

double median_step(const std::vector<double>& t, double fallback) {
  if (t.size() < 2) return fallback;
  std::vector<double> d;
  d.reserve(t.size() - 1);
  for (std::size_t i = 1; i < t.size(); ++i) d.push_back(t[i] - t[i - 1]);
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  const double m = d[d.size() / 2];
  return m > 0 ? m : fallback;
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

TrimResult trim_scan(const io::Session& s, const std::vector<io::Annotation>& given, const TrimOptions& o,
                     const std::string& path) {
  if (!s.probe_pose || s.probe_pose->size() < 2) throw InputError(path, "/streams/probe_pose: missing (trim-scan needs it)");
  if (!s.wrench || s.wrench->size() < 2) throw InputError(path, "/streams/wrench: missing (trim-scan needs it)");
  const io::PoseStream& P = *s.probe_pose;
  const io::WrenchStream& W = *s.wrench;
  const io::UltrasoundStream* U = s.ultrasound && s.ultrasound->size() && !s.ultrasound->pixels.empty() ? &*s.ultrasound : nullptr;

  std::vector<io::Annotation> areas;
  for (const auto& a : given.empty() ? s.annotations : given)
    if (a.t_end > a.t_start) areas.push_back(a);
  std::sort(areas.begin(), areas.end(), [](const auto& x, const auto& y) { return x.t_start < y.t_start; });
  if (areas.empty()) throw InputError(path, "no annotated areas of interest (annotations with t_end > t_start)");

  TrimResult r;
  double t0 = std::min(P.t.front(), W.t.front()), t1 = std::max(P.t.back(), W.t.back());
  if (U) t0 = std::min(t0, U->t.front()), t1 = std::max(t1, U->t.back());
  r.full_time_s = t1 - t0;
  r.full_distance_m = path_length(P);
  r.full_contact_distance_m = path_length(P, &W, o.contact_force_N);

  // dHash of every frame (the 9x8 Lanczos reduction is cheap next to reading the frames).
  std::vector<image::Hash64> hashes;
  if (U) {
    image::DHasher hasher;
    hashes.reserve(U->size());
    for (std::size_t i = 0; i < U->size(); ++i) {
      cv::Mat m(U->height, U->width, CV_8UC1, const_cast<std::uint8_t*>(U->frame(i)));
      hashes.push_back(hasher.hash(m));
    }
  }

  // Transitions: everything outside the areas.
  {
    double cursor = t0;
    for (const auto& a : areas) {
      if (a.t_start > cursor + 1e-9) r.removed.push_back({cursor, a.t_start, -1, "transition", "", "", "not in an annotated area of interest"});
      cursor = std::max(cursor, a.t_end);
    }
    if (t1 > cursor + 1e-9) r.removed.push_back({cursor, t1, -1, "transition", "", "", "not in an annotated area of interest"});
  }

  // Sections of the areas (overlapping annotations: the later one starts where the earlier ended).
  std::vector<Window> windows;
  double covered_until = -1e300;
  for (std::size_t k = 0; k < areas.size(); ++k) {
    const double a0 = std::max(areas[k].t_start, covered_until), a1 = areas[k].t_end;
    if (a1 <= a0) continue;
    const int n = std::max(1, static_cast<int>(std::round((a1 - a0) / o.section_s)));
    for (int i = 0; i < n; ++i) windows.push_back({a0 + (a1 - a0) * i / n, a0 + (a1 - a0) * (i + 1) / n, k});
    covered_until = a1;
  }

  PoseIndex index(o.position_tolerance_m);
  std::vector<bool> kept_sample(P.size(), false);
  const double cos_tol = std::cos(o.angle_tolerance_rad / 2.0);  // |q1.q2| = cos(angle / 2)
  auto in_contact = [&](std::size_t i) { return P.status[i] && force_at(W, P.t[i]) > o.contact_force_N; };
  std::vector<char> keep(windows.size(), 0);
  std::vector<Section> judged(windows.size());
  for (std::size_t wi = 0; wi < windows.size(); ++wi) {
    const Window& w = windows[wi];
    const auto& area = areas[w.annotation];
    Section sec{w.a, w.b, -1, "", area.organ, area.plane, "", -1, 0, -1};
    const auto first = static_cast<std::size_t>(std::lower_bound(P.t.begin(), P.t.end(), w.a) - P.t.begin());
    const auto last = static_cast<std::size_t>(std::lower_bound(P.t.begin(), P.t.end(), w.b) - P.t.begin());
    std::vector<std::size_t> contact;
    for (std::size_t i = first; i < last; ++i)
      if (in_contact(i)) contact.push_back(i);
    const std::size_t total = last > first ? last - first : 0;
    if (total == 0 || contact.size() < o.min_contact_fraction * static_cast<double>(total)) {
      sec.kind = "no_contact";
      sec.reason = "the probe was on the skin for " + std::to_string(total ? 100 * contact.size() / total : 0) +
                   "% of the section";
      judged[wi] = sec;
      continue;
    }
    std::size_t revisits = 0;
    double best_t = -1, sum_d = 0, sum_h = 0;
    std::size_t n_h = 0;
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
      if (U) {
        const std::size_t fi = nearest_index(U->t, P.t[i]), fj = nearest_index(U->t, P.t[match]);
        const int h = __builtin_popcountll(hashes[fi] ^ hashes[fj]);
        sum_h += h;
        ++n_h;
        if (h > o.dhash_threshold) continue;
      }
      ++revisits;
      best_t = P.t[match];
      sum_d += match_d;
    }
    const double fraction = static_cast<double>(revisits) / static_cast<double>(contact.size());
    if (fraction >= o.redundant_fraction) {
      sec.kind = "redundant";
      sec.matched_t_s = best_t;
      sec.matched_distance_m = sum_d / static_cast<double>(std::max<std::size_t>(1, revisits));
      sec.matched_dhash = n_h ? sum_h / static_cast<double>(n_h) : -1.0;
      char buf[256];
      std::snprintf(buf, sizeof buf, "re-images %s already kept near t = %.1f s: %.0f%% of its poses within %.1f mm%s",
                    area.organ.empty() ? "an area" : area.organ.c_str(), best_t, 100 * fraction,
                    sec.matched_distance_m * 1000, U ? " with similar images" : "");
      sec.reason = buf;
      judged[wi] = sec;
      continue;
    }
    sec.kind = "scan";
    sec.reason = "new view of " + (area.organ.empty() ? std::string("the area") : area.organ);
    keep[wi] = 1;
    judged[wi] = sec;
    for (std::size_t i : contact) {
      index.add(P.position[i], i);
      kept_sample[i] = true;
    }
  }

  // Short redundant runs inside an area, between kept sections: keep them rather than bridge.
  for (std::size_t i = 0; i < windows.size();) {
    if (keep[i] || judged[i].kind != "redundant") {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j < windows.size() && !keep[j] && judged[j].kind == "redundant" && windows[j].annotation == windows[i].annotation) ++j;
    const bool between = i > 0 && keep[i - 1] && windows[i - 1].annotation == windows[i].annotation && j < windows.size() &&
                         keep[j] && windows[j].annotation == windows[i].annotation;
    if (between && windows[j - 1].b - windows[i].a <= o.fill_gap_s + 1e-9) {
      for (std::size_t k = i; k < j; ++k) {
        keep[k] = 1;
        judged[k].kind = "scan";
        judged[k].reason = "joins two kept sections (shorter than a lift-off bridge)";
        judged[k].matched_t_s = -1;
      }
    }
    i = j;
  }

  // Merge consecutive windows of the same verdict (and area) into sections.
  struct Segment {
    double a, b;
    std::size_t annotation;
  };
  std::vector<Segment> segments;
  for (std::size_t wi = 0; wi < windows.size(); ++wi) {
    const Section& sec = judged[wi];
    if (keep[wi]) {
      if (!segments.empty() && std::abs(segments.back().b - windows[wi].a) < 1e-9) segments.back().b = windows[wi].b;
      else segments.push_back({windows[wi].a, windows[wi].b, windows[wi].annotation});
      if (!r.kept.empty() && std::abs(r.kept.back().t_end_s - sec.t_start_s) < 1e-9 && r.kept.back().organ == sec.organ)
        r.kept.back().t_end_s = sec.t_end_s;
      else r.kept.push_back(sec);
    } else {
      if (!r.removed.empty() && r.removed.back().kind == sec.kind && r.removed.back().organ == sec.organ &&
          std::abs(r.removed.back().t_end_s - sec.t_start_s) < 1e-9)
        r.removed.back().t_end_s = sec.t_end_s;
      else r.removed.push_back(sec);
    }
  }
  std::sort(r.removed.begin(), r.removed.end(), [](const auto& x, const auto& y) { return x.t_start_s < y.t_start_s; });
  if (segments.empty()) throw InputError(path, "nothing left to keep: every annotated section is redundant or out of contact");

  // Build the trimmed session.
  io::Session& out = r.trimmed;
  out.probe_pose = io::PoseStream{};
  out.probe_pose->frame = P.frame;
  out.probe_pose->body = P.body;
  out.wrench = io::WrenchStream{};
  out.wrench->frame = W.frame;
  if (U) {
    out.ultrasound = io::UltrasoundStream{};
    auto& u = *out.ultrasound;
    u.width = U->width;
    u.height = U->height;
    u.spacing_x_m = U->spacing_x_m;
    u.spacing_y_m = U->spacing_y_m;
    u.image_to_probe = U->image_to_probe;
  }
  const double pose_dt = median_step(P.t, 1.0 / 120.0), wrench_dt = median_step(W.t, 1e-3);
  auto first_valid = [&](double a, double b, bool from_end) -> std::size_t {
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
  };
  auto mean_wrench = [&](double a, double b, Eigen::Vector3d& f, Eigen::Vector3d& tau) {
    // Force at a segment's end: the mean of its last/first 50 ms (the sensor noise averaged out).
    const auto lo = static_cast<std::size_t>(std::lower_bound(W.t.begin(), W.t.end(), a) - W.t.begin());
    const auto hi = static_cast<std::size_t>(std::lower_bound(W.t.begin(), W.t.end(), b) - W.t.begin());
    f.setZero();
    tau.setZero();
    if (hi <= lo) return;
    for (std::size_t i = lo; i < hi; ++i) f += W.force[i], tau += W.torque[i];
    f /= static_cast<double>(hi - lo);
    tau /= static_cast<double>(hi - lo);
  };

  double T = 0.0;
  for (std::size_t k = 0; k < segments.size(); ++k) {
    const Segment& g = segments[k];
    if (k > 0) {
      const Segment& prev = segments[k - 1];
      const std::size_t ie = first_valid(prev.a, prev.b, true), is = first_valid(g.a, g.b, false);
      if (ie != SIZE_MAX && is != SIZE_MAX) {
        const Eigen::Vector3d pe = P.position[ie], ps = P.position[is];
        const Eigen::Quaterniond qe = P.orientation[ie], qs = P.orientation[is];
        Eigen::Vector3d fe, te, fs, ts;
        mean_wrench(prev.b - 0.05, prev.b, fe, te);
        mean_wrench(g.a, g.a + 0.05, fs, ts);
        // Off the skin along the probe's z (the face normal, pointing away from the tissue). The
        // force is not used for the direction (sliding friction tilts it), only to catch a probe
        // frame whose z points into the tissue: then against the force.
        auto away = [&](const Eigen::Vector3d& f, const Eigen::Quaterniond& q) -> Eigen::Vector3d {
          const Eigen::Vector3d z = q * Eigen::Vector3d::UnitZ();
          if (f.norm() > o.contact_force_N && z.dot(f) > 0.0) return -f.normalized() * o.lift_height_m;
          return z * o.lift_height_m;
        };
        const Eigen::Vector3d up_e = away(fe, qe), up_s = away(fs, qs);
        // Through the air on an arc: a straight chord between two lifted points on a convex body
        // (flank to flank) would cut through it, so the middle rises by half the chord along the
        // mean lift direction.
        const Eigen::Vector3d A = pe + up_e, B = ps + up_s;
        Eigen::Vector3d rise = up_e + up_s;
        rise = rise.norm() > 1e-6 ? rise.normalized() : up_e.normalized();
        const double bulge = 0.5 * (B - A).norm();
        auto arc = [&](double s) -> Eigen::Vector3d { return A + s * (B - A) + rise * (bulge * 4.0 * s * (1.0 - s)); };
        double travel = 0.0;
        for (int k = 1; k <= 64; ++k) travel += (arc(k / 64.0) - arc((k - 1) / 64.0)).norm();
        // A min-jerk profile peaks at 1.875 x the mean rate: keep the turn's peak under the limit.
        const double turn = qe.angularDistance(qs);
        const double td = std::max({o.lift_duration_s, travel / o.travel_speed_m_s, 1.875 * turn / o.travel_turn_rate_rad_s});
        const double L = o.lift_duration_s, D = 2 * L + td;
        auto pose_at = [&](double u, Eigen::Vector3d& p, Eigen::Quaterniond& q, double& wscale, bool& end_side) {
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
        };
        Section b{prev.b, g.a, T, "bridge", "", "", "", -1, 0, -1};
        char buf[200];
        std::snprintf(buf, sizeof buf, "lift-off %.0f mm, %.0f mm through the air, approach (%.1f s)", o.lift_height_m * 1000,
                      travel * 1000, D);
        b.reason = buf;
        for (double u = 0.0; u < D - 1e-9; u += pose_dt) {
          Eigen::Vector3d p;
          Eigen::Quaterniond q;
          double sc;
          bool e;
          pose_at(u, p, q, sc, e);
          if (!out.probe_pose->t.empty() && T + u <= out.probe_pose->t.back()) continue;  // strictly increasing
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
          pose_at(u, p, q, sc, e);
          if (!out.wrench->t.empty() && T + u <= out.wrench->t.back()) continue;
          out.wrench->t.push_back(T + u);
          out.wrench->force.push_back(sc * (e ? fe : fs));
          out.wrench->torque.push_back(sc * (e ? te : ts));
        }
        r.bridge_distance_m += 2 * o.lift_height_m + travel;
        out.annotations.push_back({T, T + D, "", "bridge", "bridge: " + b.reason});
        T += D;
        b.reason = "bridge: " + b.reason;
        r.bridges.push_back(b);
      }
    }
    // The segment itself, shifted to T.
    const double shift = T - g.a;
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
    if (U) {
      const std::size_t px = static_cast<std::size_t>(U->width) * static_cast<std::size_t>(U->height);
      for (std::size_t i = 0; i < U->size(); ++i) {
        if (U->t[i] < g.a || U->t[i] >= g.b) continue;
        out.ultrasound->t.push_back(U->t[i] + shift);
        out.ultrasound->pixels.insert(out.ultrasound->pixels.end(), U->frame(i), U->frame(i) + px);
      }
    }
    {
      io::PoseStream part;
      for (std::size_t i = 0; i < P.size(); ++i) {
        if (P.t[i] < g.a || P.t[i] >= g.b) continue;
        part.t.push_back(P.t[i]);
        part.position.push_back(P.position[i]);
        part.orientation.push_back(P.orientation[i]);
        part.status.push_back(P.status[i]);
      }
      r.scan_distance_smoothed_m += smoothed_path_length(part);
    }
    const auto& area = areas[g.annotation];
    out.annotations.push_back({T, T + (g.b - g.a), area.organ, area.plane, area.text});
    for (auto& kept : r.kept)
      if (kept.t_start_s >= g.a - 1e-9 && kept.t_end_s <= g.b + 1e-9) kept.trimmed_t_start_s = T + (kept.t_start_s - g.a);
    r.scan_time_s += g.b - g.a;
    T += g.b - g.a;
  }
  r.trimmed_time_s = T;
  r.trimmed_distance_m = path_length(*out.probe_pose);
  r.trimmed_contact_distance_m = path_length(*out.probe_pose, &*out.wrench, o.contact_force_N);
  r.full_distance_smoothed_m = smoothed_path_length(P);
  r.trimmed_distance_smoothed_m = smoothed_path_length(*out.probe_pose);

  // Coverage of every annotated area by the kept poses.
  for (const auto& a : areas) {
    OrganCoverage c{a.organ, a.plane, a.t_start, a.t_end, 0.0, 0.0};
    for (const auto& g : segments) c.kept_time_s += std::max(0.0, std::min(g.b, a.t_end) - std::max(g.a, a.t_start));
    std::size_t n = 0, covered = 0;
    for (std::size_t i = 0; i < P.size(); ++i) {
      if (P.t[i] < a.t_start || P.t[i] >= a.t_end || !in_contact(i)) continue;
      ++n;
      bool hit = kept_sample[i];
      if (!hit)
        index.near(P.position[i], [&](std::size_t j) {
          if (!hit && (P.position[j] - P.position[i]).norm() <= o.position_tolerance_m &&
              std::abs(P.orientation[j].dot(P.orientation[i])) >= cos_tol)
            hit = true;
        });
      covered += hit;
    }
    c.covered_fraction = n ? static_cast<double>(covered) / static_cast<double>(n) : 0.0;
    r.coverage.push_back(c);
  }

  out.metadata = s.metadata;
  nlohmann::json segs = nlohmann::json::array();
  for (const auto& k : r.kept)
    segs.push_back({{"kind", "scan"}, {"t_start_s", k.trimmed_t_start_s}, {"t_end_s", k.trimmed_t_start_s + (k.t_end_s - k.t_start_s)},
                    {"source_t_start_s", k.t_start_s}, {"source_t_end_s", k.t_end_s}, {"organ", k.organ}});
  for (const auto& b : r.bridges)
    segs.push_back({{"kind", "bridge"}, {"t_start_s", b.trimmed_t_start_s},
                    {"t_end_s", b.trimmed_t_start_s + 0.0}, {"source_t_start_s", b.t_start_s}, {"source_t_end_s", b.t_end_s},
                    {"description", b.reason}});
  std::sort(segs.begin(), segs.end(), [](const nlohmann::json& x, const nlohmann::json& y) { return x["t_start_s"].get<double>() < y["t_start_s"].get<double>(); });
  // Bridge ends: the start of the next segment.
  for (std::size_t i = 0; i < segs.size(); ++i)
    if (segs[i]["kind"] == "bridge") segs[i]["t_end_s"] = i + 1 < segs.size() ? segs[i + 1]["t_start_s"].get<double>() : T;
  out.metadata["trim"] = {{"segments", segs}, {"options", o.to_json()},
                          {"note", "bridges (kind 'bridge', annotations with plane 'bridge') are planned lift-off / air / "
                                   "approach moves, not recorded data: no images, force ramped to zero and back"}};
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
