#include "plan/rib_sweeps.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>

#include "core/errors.h"
#include "io/json_schema.h"

namespace robus::plan {

namespace {

// Every number of a document must be finite (a JSON library may write 1e999 for infinity).
void check_finite(const nlohmann::json& j, const std::string& where, const std::string& path) {
  if (j.is_number_float() && !std::isfinite(j.get<double>()))
    throw InputError(path, (where.empty() ? std::string("/") : where) + " is not a finite number");
  if (j.is_array())
    for (std::size_t i = 0; i < j.size(); ++i) check_finite(j[i], where + "/" + std::to_string(i), path);
  if (j.is_object())
    for (const auto& [k, v] : j.items()) check_finite(v, where + "/" + k, path);
}

Eigen::Vector3d vec3(const nlohmann::json& a) { return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()}; }

double point_segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double s = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + s * ab - p).norm();
}

std::vector<char> used_vertices(const mesh::SurfaceMesh& m) {
  std::vector<char> used(m.vertices.size(), 0);
  for (const auto& t : m.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
  return used;
}

int nearest_vertex(const mesh::SurfaceMesh& m, const std::vector<char>& used, const Eigen::Vector3d& p, double* dist) {
  int best = -1;
  double bd = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    if (!used[i]) continue;
    const double d = (m.vertices[i] - p).squaredNorm();
    if (d < bd) {
      bd = d;
      best = static_cast<int>(i);
    }
  }
  if (dist) *dist = std::sqrt(bd);
  return best;
}

// The binormal nominal projected onto the plane perpendicular to n (head to toe when the
// nominal is along n).
Eigen::Vector3d project_binormal(const Eigen::Vector3d& nominal, const Eigen::Vector3d& n) {
  Eigen::Vector3d b = nominal - nominal.dot(n) * n;
  if (b.norm() < 1e-6) b = -Eigen::Vector3d::UnitZ() - (-n.z()) * n;
  if (b.norm() < 1e-6) b = Eigen::Vector3d::UnitX() - n.x() * n;
  return b.normalized();
}

Eigen::Quaterniond continuous(const Eigen::Matrix3d& R, const Eigen::Quaterniond* prev) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (prev && q.dot(*prev) < 0) q.coeffs() = -q.coeffs();
  return q;
}

// Arc-length sampling of a polyline.
struct Polyline {
  const std::vector<Eigen::Vector3d>* pts;
  std::vector<double> cum;
  explicit Polyline(const std::vector<Eigen::Vector3d>& p) : pts(&p), cum(p.size(), 0.0) {
    for (std::size_t i = 1; i < p.size(); ++i) cum[i] = cum[i - 1] + (p[i] - p[i - 1]).norm();
  }
  double length() const { return cum.empty() ? 0.0 : cum.back(); }
  Eigen::Vector3d at(double s) const {
    const auto& p = *pts;
    if (p.size() == 1) return p[0];
    const auto it = std::upper_bound(cum.begin(), cum.end(), s);
    std::size_t i = it == cum.begin() ? 0 : static_cast<std::size_t>(it - cum.begin()) - 1;
    i = std::min(i, p.size() - 2);
    const double l = cum[i + 1] - cum[i];
    const double a = l > 0 ? std::clamp((s - cum[i]) / l, 0.0, 1.0) : 0.0;
    return p[i] + a * (p[i + 1] - p[i]);
  }
};

}  // namespace

// --- RIBS.json -----------------------------------------------------------------------------

std::vector<Eigen::Vector3d> RibBoundary::chain() const {
  std::vector<Eigen::Vector3d> c(left.rbegin(), left.rend());
  if (start) c.push_back(*start);
  c.insert(c.end(), right.begin(), right.end());
  return c;
}

std::vector<Eigen::Vector3d> RibBoundary::region_chain() const {
  std::vector<Eigen::Vector3d> c = chain();
  if (left_border && !left.empty()) c.insert(c.begin(), *left_border);
  if (right_border && !right.empty()) c.push_back(*right_border);
  return c;
}

RibBoundary parse_rib_boundary(const nlohmann::json& doc, const std::string& path) {
  io::validate_input_json(doc, "ribs", path);
  check_finite(doc, "", path);
  RibBoundary r;
  const auto& b = doc.at("boundary");
  for (const auto& p : b.at("left")) r.left.push_back(vec3(p));
  for (const auto& p : b.at("right")) r.right.push_back(vec3(p));
  if (b.contains("start_m") && b["start_m"].is_array()) r.start = vec3(b["start_m"]);
  for (const auto& p : doc.at("lateral_centres")) r.lateral_centres.push_back(vec3(p));
  // Per side: the first border row after the last boundary row, and its outermost soft point.
  for (const std::string side : {"left", "right"}) {
    int last_boundary = -1, border = -1;
    for (const auto& row : doc.at("rows")) {
      if (!row.contains(side) || !row[side].is_object()) continue;
      const std::string status = row[side].at("status").get<std::string>();
      const int index = row.at("row").get<int>();
      if (status == "boundary") last_boundary = std::max(last_boundary, index);
    }
    for (const auto& row : doc.at("rows")) {
      if (!row.contains(side) || !row[side].is_object()) continue;
      const int index = row.at("row").get<int>();
      if (row[side].at("status").get<std::string>() == "border" && index > last_boundary &&
          (border < 0 || index < border))
        border = index;
    }
    if (last_boundary < 0 || border < 0) continue;
    double best = -1.0;
    for (const auto& m : doc.at("measurements"))
      if (m.at("row").get<int>() == border && m.at("side").get<std::string>() == side &&
          m.at("class").get<std::string>() == "soft" && m.at("offset_m").get<double>() > best) {
        best = m["offset_m"].get<double>();
        (side == "left" ? r.left_border : r.right_border) = vec3(m.at("position_m"));
      }
  }
  const std::size_t n = r.left.size() + r.right.size() + (r.start ? 1 : 0);
  if (n < 2)
    throw InputError(path, "the rib boundary has " + std::to_string(n) +
                               " point(s) (boundary.left, boundary.right, boundary.start_m); the sweeps need at least 2");
  return r;
}

RibBoundary read_rib_boundary(const std::string& path) { return parse_rib_boundary(io::read_json_file(path), path); }

RibBoundary read_truth_rib_boundary(const std::string& path) {
  const nlohmann::json doc = io::read_json_file(path);
  io::validate_input_json(doc, "phantom-truth", path);
  check_finite(doc.at("rib_boundary"), "/rib_boundary", path);
  RibBoundary r;
  for (const auto& p : doc["rib_boundary"].at("left")) r.left.push_back(vec3(p));
  for (const auto& p : doc["rib_boundary"].at("right")) r.right.push_back(vec3(p));
  if (r.left.size() + r.right.size() < 2) throw InputError(path, "rib_boundary has fewer than 2 points");
  return r;
}

// --- the rib region ---------------------------------------------------------------------------

RibRegion::RibRegion(std::vector<Eigen::Vector3d> chain, double reach) {
  if (chain.size() < 2) throw std::invalid_argument("a rib boundary needs at least 2 points");
  if (chain.front().x() > chain.back().x()) std::reverse(chain.begin(), chain.end());
  // Extend an end e (previous point p) outward to |x| = reach along the end segment; horizontally
  // when that segment turns back toward the midline or is steeper than 80 degrees.
  auto extend = [&](const Eigen::Vector3d& e, const Eigen::Vector3d& p, double side) -> std::optional<Eigen::Vector3d> {
    if (side * e.x() >= reach) return std::nullopt;
    Eigen::Vector3d d = e - p;
    const double dxz = std::hypot(d.x(), d.z());
    if (!(side * d.x() > std::cos(80.0 * M_PI / 180.0) * dxz)) d = Eigen::Vector3d(side, 0.0, 0.0);
    const double s = (side * reach - e.x()) / d.x();
    return e + s * d;
  };
  const auto l = extend(chain[0], chain[1], -1.0);
  const auto r = extend(chain[chain.size() - 1], chain[chain.size() - 2], +1.0);
  if (l) chain.insert(chain.begin(), *l);
  if (r) chain.push_back(*r);
  chain_ = std::move(chain);
  double ztop = -std::numeric_limits<double>::infinity();
  for (const auto& p : chain_) {
    polygon_.emplace_back(p.x(), p.z());
    ztop = std::max(ztop, p.z());
  }
  ztop += 10.0;
  polygon_.emplace_back(chain_.back().x(), ztop);
  polygon_.emplace_back(chain_.front().x(), ztop);
}

bool RibRegion::contains(const Eigen::Vector3d& p) const {
  const double x = p.x(), z = p.z();
  bool inside = false;
  for (std::size_t i = 0, j = polygon_.size() - 1; i < polygon_.size(); j = i++) {
    const auto& a = polygon_[i];
    const auto& b = polygon_[j];
    if ((a.y() > z) != (b.y() > z)) {
      const double xc = a.x() + (z - a.y()) / (b.y() - a.y()) * (b.x() - a.x());
      if (x < xc) inside = !inside;
    }
  }
  return inside;
}

double RibRegion::distance(const Eigen::Vector3d& p) const {
  // In the table plane: the probe face's ends lie off the skin (in its tangent plane), where a 3-D
  // distance would mostly measure how far the skin curves away.
  const Eigen::Vector3d q(p.x(), 0.0, p.z());
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < chain_.size(); ++i) {
    const Eigen::Vector3d a(chain_[i].x(), 0.0, chain_[i].z()), b(chain_[i + 1].x(), 0.0, chain_[i + 1].z());
    d = std::min(d, point_segment_distance(q, a, b));
  }
  return d;
}

double polyline_distance(const std::vector<Eigen::Vector3d>& pl, const Eigen::Vector3d& p) {
  if (pl.size() == 1) return (pl[0] - p).norm();
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < pl.size(); ++i) d = std::min(d, point_segment_distance(p, pl[i], pl[i + 1]));
  return d;
}

double lateral_reach(const mesh::SurfaceMesh& m) {
  double r = 0.0;
  for (const auto& v : m.vertices) r = std::max(r, std::abs(v.x()));
  return r + 0.05;
}

double face_signed_distance(const Waypoint& w, const RibRegion& region, double h) {
  const Eigen::Vector3d t = w.orientation * Eigen::Vector3d::UnitX();
  double d = std::numeric_limits<double>::infinity();
  for (double k : {-1.0, -0.5, 0.0, 0.5, 1.0}) d = std::min(d, region.signed_distance(w.position + k * h * t));
  return d;
}

Clearance path_clearance(const TransducerPath& path, const RibRegion& region, double h) {
  Clearance c;
  if (path.waypoints.empty()) return c;
  c.min_centre_m = c.min_face_m = std::numeric_limits<double>::infinity();
  double sum = 0.0;
  for (const auto& w : path.waypoints) {
    const double d = region.signed_distance(w.position);
    sum += d;
    c.min_centre_m = std::min(c.min_centre_m, d);
    if (d < 0) ++c.waypoints_inside;
    c.min_face_m = std::min(c.min_face_m, face_signed_distance(w, region, h));
  }
  c.mean_centre_m = sum / static_cast<double>(path.waypoints.size());
  return c;
}

// --- the under-rib sweep ----------------------------------------------------------------------

Eigen::Matrix3d under_rib_frame(const Eigen::Vector3d& ns, const Eigen::Vector3d& binormal_nominal, double tilt) {
  const Eigen::Vector3d b0 = project_binormal(binormal_nominal, ns);
  const Eigen::Vector3d t0 = b0.cross(ns);
  // Rotating n about t: n' = n cos(a) + (t x n) sin(a) = n cos(a) - b sin(a).
  const Eigen::AngleAxisd rotation(tilt, t0);
  const Eigen::Vector3d n = (rotation * ns).normalized();
  // The nominal lies in the plane of ns and b0, which holds n: projected onto the plane
  // perpendicular to n it is +-(b0 rotated like n). It is + unless the nominal is steeper than the
  // tilt (more than 90 deg - |tilt| out of the tangent plane), where the projection would flip
  // the frame by 180 deg about n; the rotated b0 keeps the frame continuous there.
  const Eigen::Vector3d b = (rotation * b0).normalized();
  Eigen::Matrix3d R;
  R.col(0) = b.cross(n);
  R.col(1) = b;
  R.col(2) = n;
  return R;
}

UnderRibSweep plan_under_rib(const mesh::SurfaceMesh& m, const mesh::MeshSurface& surface, const RibBoundary& ribs,
                             const UnderRibOptions& o) {
  if (ribs.lateral_centres.empty())
    throw std::invalid_argument("the rib boundary has no lateral centre point (the under-rib binormal points to the last one)");
  UnderRibSweep out;
  out.chain = ribs.chain();
  out.binormal_target = ribs.lateral_centres.back();
  const auto used = used_vertices(m);
  std::vector<Eigen::Vector3d> targets = out.chain;
  if (o.offset_m != 0.0 && out.chain.size() >= 2) {
    // Perpendicular to the chain in the table plane, on the side away from the rib region; the
    // shifted point goes onto the top of the skin (nearest top-facing vertex seen from above).
    const RibRegion region(ribs.region_chain(), lateral_reach(m));
    const auto& N = surface.normals();
    const std::size_t n = out.chain.size();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d a = out.chain[i == 0 ? 0 : i - 1], b = out.chain[i + 1 < n ? i + 1 : n - 1];
      Eigen::Vector3d dir(-(b.z() - a.z()), 0.0, b.x() - a.x());
      if (dir.norm() < 1e-9) continue;
      dir.normalize();
      if (region.contains(out.chain[i] + 0.001 * dir)) dir = -dir;
      const Eigen::Vector3d q = out.chain[i] + o.offset_m * dir;
      int best = -1;
      double bd = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < m.vertices.size(); ++k) {
        if (!used[k] || N[k].y() < 0.2) continue;
        const double dx = m.vertices[k].x() - q.x(), dz = m.vertices[k].z() - q.z();
        if (dx * dx + dz * dz < bd) {
          bd = dx * dx + dz * dz;
          best = static_cast<int>(k);
        }
      }
      if (best >= 0) targets[i] = m.vertices[best];
    }
  }
  for (const auto& p : targets) {
    double d = 0.0;
    const int v = nearest_vertex(m, used, p, &d);
    out.max_snap_distance_m = std::max(out.max_snap_distance_m, d);
    if (v >= 0 && (out.vertices.empty() || out.vertices.back() != v)) out.vertices.push_back(v);
  }
  if (out.vertices.size() < 2)
    throw std::invalid_argument("the rib boundary points snap to fewer than 2 distinct mesh vertices");
  mesh::GeodesicNetwork network(m);
  std::vector<int> ids;
  for (std::size_t i = 0; i + 1 < out.vertices.size(); ++i) ids.push_back(network.add_path(out.vertices[i], out.vertices[i + 1]));
  network.shorten(o.geodesic);
  for (std::size_t i = 0; i < ids.size(); ++i)
    out.legs.push_back({Leg::Kind::kLateral, out.vertices[i], out.vertices[i + 1], network.path(ids[i])});
  out.path = build_path(out.legs, surface, o.path);
  // build_path's frame has the (smoothed) surface normal as z: keep it as n_s and re-frame.
  out.tilt_min_deg = std::numeric_limits<double>::infinity();
  out.tilt_max_deg = -out.tilt_min_deg;
  Eigen::Quaterniond prev;
  for (std::size_t i = 0; i < out.path.waypoints.size(); ++i) {
    auto& w = out.path.waypoints[i];
    const Eigen::Vector3d ns = w.orientation * Eigen::Vector3d::UnitZ();
    Eigen::Vector3d nominal = out.binormal_target - w.position;
    if (nominal.norm() < 0.01) nominal = -Eigen::Vector3d::UnitZ();  // at the target itself: head to toe
    const Eigen::Matrix3d R = under_rib_frame(ns, nominal.normalized(), o.tilt_rad);
    w.orientation = continuous(R, i ? &prev : nullptr);
    prev = w.orientation;
    const double tilt = std::acos(std::clamp(R.col(2).dot(ns), -1.0, 1.0)) * 180.0 / M_PI;
    out.tilt_min_deg = std::min(out.tilt_min_deg, tilt);
    out.tilt_max_deg = std::max(out.tilt_max_deg, tilt);
  }
  return out;
}

// --- the soft-tissue sweep --------------------------------------------------------------------

SoftTissueSweep plan_soft_tissue(const mesh::SurfaceMesh& m, const mesh::MeshSurface& surface, const RibBoundary& ribs,
                                 const SoftTissueOptions& o) {
  const RibRegion region(ribs.region_chain(), lateral_reach(m));
  const auto full = plan_serpentine(m, o.serpentine);
  const auto used = used_vertices(m);
  const auto& N = surface.normals();
  const double h = o.face_half_length_m;
  // The probe face at p (surface normal n, t as build_path makes it) is out of the rib region.
  auto allowed = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    const Eigen::Vector3d t = project_binormal(o.path.binormal_nominal, n).cross(n);
    for (double k : {0.0, -1.0, 1.0, -0.5, 0.5}) {
      if (region.signed_distance(p + k * h * t) < o.clearance_m) return false;
      if (h <= 0.0) break;
    }
    return true;
  };
  auto allowed_at = [&](const Eigen::Vector3d& p) {
    const auto cp = surface.closest_point(p);
    return allowed(cp.position, surface.normal(cp.face, cp.barycentric));
  };
  auto allowed_vertex = [&](int v) { return allowed(m.vertices[v], N[v]); };
  auto path_allowed = [&](const mesh::GeodesicPath& g) {
    const Polyline pl(g.points);
    const int n = std::max(1, static_cast<int>(std::ceil(pl.length() / o.sample_spacing_m)));
    for (int k = 0; k <= n; ++k)
      if (!allowed_at(pl.at(pl.length() * k / n))) return false;
    return true;
  };
  // The allowed vertex nearest to p (within 2 cm), or -1.
  auto snap_allowed = [&](const Eigen::Vector3d& p) {
    std::vector<std::pair<double, int>> near;
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      if (!used[i]) continue;
      const double d = (m.vertices[i] - p).squaredNorm();
      if (d < 0.02 * 0.02) near.push_back({d, static_cast<int>(i)});
    }
    std::sort(near.begin(), near.end());
    for (const auto& [d, v] : near)
      if (allowed_vertex(v)) return v;
    return -1;
  };

  SoftTissueSweep out;
  struct Piece {
    int leg;           // index in `full`
    int from, to;      // mesh vertices
    bool at_start, at_end;  // the piece begins / ends where the full leg does
    mesh::GeodesicPath path;
  };
  std::vector<Piece> pieces;
  for (std::size_t li = 0; li < full.size(); ++li) {
    const Leg& leg = full[li];
    if (leg.kind != Leg::Kind::kLateral) continue;
    ++out.full_lateral_legs;
    const Polyline pl(leg.path.points);
    const double len = pl.length();
    out.full_lateral_length_m += len;
    const int n = std::max(1, static_cast<int>(std::ceil(len / o.sample_spacing_m)));
    std::vector<char> ok(static_cast<std::size_t>(n) + 1);
    for (int k = 0; k <= n; ++k) ok[k] = allowed_at(pl.at(len * k / n));
    // The cut between an allowed sample and the next one that is not, by bisection.
    auto cut = [&](double s_ok, double s_bad) {
      for (int it = 0; it < 8; ++it) {
        const double s = 0.5 * (s_ok + s_bad);
        (allowed_at(pl.at(s)) ? s_ok : s_bad) = s;
      }
      return s_ok;
    };
    int kept_here = 0;
    for (int k = 0; k <= n;) {
      if (!ok[k]) {
        ++k;
        continue;
      }
      int e = k;
      while (e + 1 <= n && ok[e + 1]) ++e;
      const double sa = k == 0 ? 0.0 : cut(len * k / n, len * (k - 1) / n);
      const double sb = e == n ? len : cut(len * e / n, len * (e + 1) / n);
      k = e + 1;
      if (sb - sa < o.min_piece_m) continue;
      Piece p{static_cast<int>(li), -1, -1, sa == 0.0, sb == len, {}};
      p.from = p.at_start ? leg.from_vertex : snap_allowed(pl.at(sa));
      p.to = p.at_end ? leg.to_vertex : snap_allowed(pl.at(sb));
      if (p.from < 0 || p.to < 0 || p.from == p.to) continue;
      p.path = (p.at_start && p.at_end) ? leg.path : mesh::geodesic(m, p.from, p.to, o.serpentine.geodesic);
      out.kept_lateral_length_m += p.path.length_m;
      pieces.push_back(std::move(p));
      ++kept_here;
    }
    if (kept_here == 0) ++out.removed_legs;
  }
  if (pieces.empty()) throw std::invalid_argument("no part of the transverse sweep lies outside the rib region");
  out.kept_pieces = static_cast<int>(pieces.size());

  // Reconnection a -> b that stays out of the rib region: the geodesic, or, when it enters the
  // region, two reconnections through an allowed vertex caudal of the midpoint.
  std::function<void(int, int, int, std::vector<mesh::GeodesicPath>&)> connect = [&](int a, int b, int depth,
                                                                                     std::vector<mesh::GeodesicPath>& legs) {
    auto g = mesh::geodesic(m, a, b, o.serpentine.geodesic);
    if (path_allowed(g)) {
      legs.push_back(std::move(g));
      return;
    }
    if (depth >= o.max_detour_depth)
      throw std::invalid_argument("cannot reconnect the soft-tissue pieces outside the rib region (vertices " +
                                  std::to_string(a) + " and " + std::to_string(b) + ")");
    const Eigen::Vector3d mid = 0.5 * (m.vertices[a] + m.vertices[b]);
    int via = -1;
    for (double dz = 0.005; dz < 0.4 && via < 0; dz += 0.005) {
      // The top-facing vertex nearest (in x, z) to the point dz toward the feet of the midpoint.
      double best = 0.004 * 0.004;
      int cand = -1;
      for (std::size_t i = 0; i < m.vertices.size(); ++i) {
        if (!used[i] || N[i].y() < 0.2) continue;
        const double dx = m.vertices[i].x() - mid.x(), dzz = m.vertices[i].z() - (mid.z() - dz);
        const double d = dx * dx + dzz * dzz;
        if (d < best) {
          best = d;
          cand = static_cast<int>(i);
        }
      }
      if (cand >= 0 && cand != a && cand != b && allowed_vertex(cand)) via = cand;
    }
    if (via < 0)
      throw std::invalid_argument("cannot reconnect the soft-tissue pieces outside the rib region (no vertex caudal of "
                                  "vertices " + std::to_string(a) + " and " + std::to_string(b) + ")");
    ++out.detours;
    connect(a, via, depth + 1, legs);
    connect(via, b, depth + 1, legs);
  };

  for (std::size_t i = 0; i < pieces.size(); ++i) {
    if (i > 0) {
      const Piece& p = pieces[i - 1];
      const Piece& q = pieces[i];
      std::vector<mesh::GeodesicPath> links;
      // The full sweep's own connecting leg when both ends are untouched and it stays out.
      if (p.at_end && q.at_start && q.leg == p.leg + 2 && full[p.leg + 1].kind == Leg::Kind::kConnecting &&
          full[p.leg + 1].from_vertex == p.to && full[p.leg + 1].to_vertex == q.from && path_allowed(full[p.leg + 1].path))
        links.push_back(full[p.leg + 1].path);
      else if (p.to != q.from)
        connect(p.to, q.from, 0, links);
      for (auto& g : links) {
        const int from = g.path_vertices.empty() ? -1 : g.path_vertices.front();
        const int to = g.path_vertices.empty() ? -1 : g.path_vertices.back();
        out.legs.push_back({Leg::Kind::kConnecting, from, to, std::move(g)});
      }
    }
    out.legs.push_back({Leg::Kind::kLateral, pieces[i].from, pieces[i].to, pieces[i].path});
  }
  out.path = build_path(out.legs, surface, o.path);
  if (o.fan.tilt_rad != 0.0) {
    SubcostalFanOptions fan = o.fan;
    fan.face_half_length_m = h;
    auto fanned = add_subcostal_fans(out.path, out.legs, region, fan);
    out.path = std::move(fanned.path);
    out.fans = std::move(fanned.fans);
  }
  out.clearance = path_clearance(out.path, region, h);
  return out;
}

}  // namespace robus::plan
