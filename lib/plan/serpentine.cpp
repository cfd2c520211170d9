#include "plan/serpentine.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <queue>
#include <stdexcept>

namespace robus::plan {

SerpentineOptions sagittal_axes(double width_m) {
  SerpentineOptions o;
  o.width_m = width_m;
  o.u_long = Eigen::Vector3d::UnitZ();
  o.u_lat = -Eigen::Vector3d::UnitX();
  return o;
}

SerpentineOptions transverse_axes(double width_m) {
  SerpentineOptions o;
  o.width_m = width_m;
  o.u_long = Eigen::Vector3d::UnitX();
  o.u_lat = -Eigen::Vector3d::UnitZ();
  return o;
}

std::vector<Leg> plan_serpentine(const mesh::SurfaceMesh& m, const SerpentineOptions& o) {
  if (!(o.width_m > 0.0)) throw std::invalid_argument("sweep width must be positive");
  const Eigen::Vector3d ul = o.u_long.normalized(), ut = o.u_lat.normalized();
  // Only vertices that belong to a triangle take part.
  std::vector<char> used(m.vertices.size(), 0);
  for (const auto& t : m.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
  // The longitudinal coordinate of every vertex: ambient v . u_long, or (surface bands) the
  // maximum minus the graph distance over mesh edges from the start edge.
  std::vector<double> coord(m.vertices.size(), 0.0);
  for (std::size_t i = 0; i < m.vertices.size(); ++i) coord[i] = m.vertices[i].dot(ul);
  double lmin = std::numeric_limits<double>::infinity(), lmax = -lmin;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    if (!used[i]) continue;
    lmin = std::min(lmin, coord[i]);
    lmax = std::max(lmax, coord[i]);
  }
  if (o.band_metric == SerpentineOptions::BandMetric::kSurface) {
    std::vector<std::vector<std::pair<int, double>>> adj(m.vertices.size());
    for (const auto& t : m.triangles)
      for (int k = 0; k < 3; ++k) {
        const int a = t[k], b = t[(k + 1) % 3];
        const double len = (m.vertices[a] - m.vertices[b]).norm();
        adj[a].push_back({b, len});
        adj[b].push_back({a, len});
      }
    std::vector<double> dist(m.vertices.size(), std::numeric_limits<double>::infinity());
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
    // Start edge: along the whole start side, the vertex of maximum coordinate in every 5 mm
    // bin of the lateral coordinate, starting at its ambient offset from the maximum.
    std::map<long, int> side;
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      if (!used[i]) continue;
      const long bin = static_cast<long>(std::floor(m.vertices[i].dot(ut) / 0.005));
      auto it = side.find(bin);
      if (it == side.end() || coord[i] > coord[static_cast<std::size_t>(it->second)]) side[bin] = static_cast<int>(i);
    }
    for (const auto& [bin, i] : side) {
      dist[static_cast<std::size_t>(i)] = lmax - coord[static_cast<std::size_t>(i)];
      heap.push({dist[static_cast<std::size_t>(i)], i});
    }
    while (!heap.empty()) {
      const auto [d, u] = heap.top();
      heap.pop();
      if (d > dist[u]) continue;
      for (const auto& [v, len] : adj[u])
        if (d + len < dist[v]) {
          dist[v] = d + len;
          heap.push({dist[v], v});
        }
    }
    lmin = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      if (!used[i]) continue;
      if (!std::isfinite(dist[i])) throw std::invalid_argument("mesh is not connected: surface bands need one component");
      coord[i] = lmax - dist[i];
      lmin = std::min(lmin, coord[i]);
    }
  }
  if (!(lmax - o.width_m > lmin))
    throw std::invalid_argument("sweep width " + std::to_string(o.width_m) + " m is wider than the mesh along the longitudinal axis");

  mesh::GeodesicNetwork network(m);
  struct Pending { Leg::Kind kind; int from, to, id; };
  std::vector<Pending> pending;
  double v_long = lmax;
  Eigen::Vector3d d_lat = ut;
  int prev = -1;
  while (v_long - o.width_m > lmin) {
    int vmin = -1, vmax = -1;
    const double centre = v_long - 0.5 * o.width_m, half_slab = 0.5 * o.centre_slab_fraction * o.width_m;
    for (int attempt = 0; attempt < 2 && vmin < 0; ++attempt) {
      // First the centre slab of the band; the whole band R if the slab holds no vertex.
      const bool whole_band = attempt == 1 || o.centre_slab_fraction <= 0.0;
      double smin = std::numeric_limits<double>::infinity(), smax = -smin;
      for (std::size_t i = 0; i < m.vertices.size(); ++i) {
        if (!used[i]) continue;
        const double s = coord[i];
        if (s < v_long - o.width_m || s >= v_long) continue;  // R
        if (!whole_band && std::abs(s - centre) > half_slab) continue;
        const double lat = m.vertices[i].dot(d_lat);
        if (lat < smin) { smin = lat; vmin = static_cast<int>(i); }
        if (lat > smax) { smax = lat; vmax = static_cast<int>(i); }
      }
    }
    if (vmin >= 0 && vmax >= 0 && vmin != vmax) {
      if (prev >= 0 && prev != vmin)
        pending.push_back({Leg::Kind::kConnecting, prev, vmin, network.add_path(prev, vmin)});
      pending.push_back({Leg::Kind::kLateral, vmin, vmax, network.add_path(vmin, vmax)});
      prev = vmax;
    }
    v_long -= o.width_m;
    d_lat = -d_lat;
  }
  network.shorten(o.geodesic);
  std::vector<Leg> legs;
  legs.reserve(pending.size());
  for (const auto& p : pending) legs.push_back({p.kind, p.from, p.to, network.path(p.id)});
  return legs;
}

TransducerPath build_path(const std::vector<Leg>& legs, const mesh::MeshSurface& surface, const PathOptions& o) {
  if (!(o.speed_m_per_s > 0.0)) throw std::invalid_argument("speed must be positive");
  if (!(o.spacing_m > 0.0)) throw std::invalid_argument("waypoint spacing must be positive");
  TransducerPath out;
  double s_total = 0.0;
  Eigen::Quaterniond prev_q = Eigen::Quaterniond::Identity();
  bool have_prev = false;
  std::vector<Eigen::Vector3d> normals;  // interpolated normal of every waypoint
  std::vector<double> arc;               // its arc length along the whole path
  for (std::size_t li = 0; li < legs.size(); ++li) {
    const auto& pts = legs[li].path.points;
    if (pts.size() < 2) continue;
    const std::size_t first = out.waypoints.size();
    // Resample the polyline at equal arc length.
    std::vector<double> cum(pts.size(), 0.0);
    for (std::size_t i = 1; i < pts.size(); ++i) cum[i] = cum[i - 1] + (pts[i] - pts[i - 1]).norm();
    const double len = cum.back();
    const int n = std::max(1, static_cast<int>(std::ceil(len / o.spacing_m)));
    std::size_t seg = 0;
    // The first sample of every leg after the first repeats the previous leg's end: skip it.
    for (int k = (li == 0 || out.waypoints.empty()) ? 0 : 1; k <= n; ++k) {
      const double s = len * k / n;
      while (seg + 2 < pts.size() && cum[seg + 1] < s) ++seg;
      const double seg_len = cum[seg + 1] - cum[seg];
      const double a = seg_len > 0 ? (s - cum[seg]) / seg_len : 0.0;
      const Eigen::Vector3d p = pts[seg] + a * (pts[seg + 1] - pts[seg]);
      // The geodesic knows the input face of every segment: interpolate the vertex normals
      // there with the point's barycentric coordinates (the paper's surface representation).
      const auto& faces = legs[li].path.segment_faces;
      int face;
      Eigen::Vector3d bary;
      if (seg < faces.size() && faces[seg] >= 0) {
        face = faces[seg];
        bary = surface.barycentric(face, p).cwiseMax(0.0);
        bary /= bary.sum();
      } else {
        const auto cp = surface.closest_point(p);
        face = cp.face;
        bary = cp.barycentric;
      }
      const Eigen::Vector3d position = surface.position(face, bary);
      const Eigen::Vector3d nrm = surface.normal(face, bary);
      normals.push_back(nrm);
      arc.push_back(s_total + s);
      Eigen::Vector3d b = o.binormal_nominal - o.binormal_nominal.dot(nrm) * nrm;
      if (b.norm() < 1e-6) b = Eigen::Vector3d::UnitZ() - nrm.z() * nrm;  // nominal along the normal
      b.normalize();
      const Eigen::Vector3d t = b.cross(nrm);
      Eigen::Matrix3d R;
      R.col(0) = t;
      R.col(1) = b;
      R.col(2) = nrm;
      Eigen::Quaterniond q(R);
      q.normalize();
      if (have_prev && q.dot(prev_q) < 0) q.coeffs() = -q.coeffs();  // continuous sign
      prev_q = q;
      have_prev = true;
      Waypoint w;
      w.t_s = (s_total + s) / o.speed_m_per_s;
      w.position = position;
      w.orientation = q;
      w.force_N = o.force_N;
      w.leg = static_cast<int>(li);
      out.waypoints.push_back(w);
    }
    s_total += len;
    out.leg_waypoints.emplace_back(first, out.waypoints.size() - 1);
  }
  out.length_m = s_total;
  out.duration_s = s_total / o.speed_m_per_s;
  if (o.normal_smoothing_m > 0.0 && !normals.empty()) {
    const double sigma = o.normal_smoothing_m;
    std::size_t lo = 0;
    have_prev = false;
    for (std::size_t i = 0; i < normals.size(); ++i) {
      while (arc[i] - arc[lo] > 3.0 * sigma) ++lo;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (std::size_t j = lo; j < normals.size() && arc[j] - arc[i] <= 3.0 * sigma; ++j) {
        const double d = (arc[j] - arc[i]) / sigma;
        sum += std::exp(-0.5 * d * d) * normals[j];
      }
      const Eigen::Vector3d nrm = sum.norm() > 1e-9 ? Eigen::Vector3d(sum.normalized()) : normals[i];
      Eigen::Vector3d b = o.binormal_nominal - o.binormal_nominal.dot(nrm) * nrm;
      if (b.norm() < 1e-6) b = Eigen::Vector3d::UnitZ() - nrm.z() * nrm;
      b.normalize();
      Eigen::Matrix3d R;
      R.col(0) = b.cross(nrm);
      R.col(1) = b;
      R.col(2) = nrm;
      Eigen::Quaterniond q(R);
      q.normalize();
      if (have_prev && q.dot(prev_q) < 0) q.coeffs() = -q.coeffs();
      prev_q = q;
      have_prev = true;
      out.waypoints[i].orientation = q;
    }
  }
  return out;
}

double footprint_coverage(const mesh::MeshSurface& surface, const TransducerPath& path, double width_m,
                          double border_margin_m) {
  const auto& V = surface.vertices();
  const auto& T = surface.triangles();
  // Boundary vertices (edges with one face).
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : T)
    for (int k = 0; k < 3; ++k) {
      int a = t[k], b = t[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      ++edges[{a, b}];
    }
  std::vector<Eigen::Vector3d> boundary;
  for (const auto& [e, n] : edges)
    if (n == 1) boundary.push_back(0.5 * (V[e.first] + V[e.second]));
  // Spatial hash of waypoints for the footprint test.
  const double cell = std::max(width_m, 0.01);
  auto key = [&](const Eigen::Vector3d& p) {
    return std::array<long, 3>{static_cast<long>(std::floor(p.x() / cell)), static_cast<long>(std::floor(p.y() / cell)),
                               static_cast<long>(std::floor(p.z() / cell))};
  };
  std::map<std::array<long, 3>, std::vector<std::size_t>> grid;
  for (std::size_t i = 0; i < path.waypoints.size(); ++i) grid[key(path.waypoints[i].position)].push_back(i);
  double spacing = 0.0;
  for (std::size_t i = 1; i < path.waypoints.size(); ++i)
    spacing = std::max(spacing, (path.waypoints[i].position - path.waypoints[i - 1].position).norm());
  const double half_b = 0.5 * spacing + 1e-4;  // consecutive footprints overlap along the path
  double total = 0.0, covered = 0.0;
  for (int f = 0; f < static_cast<int>(T.size()); ++f) {
    const Eigen::Vector3d c = (V[T[f][0]] + V[T[f][1]] + V[T[f][2]]) / 3.0;
    double dmin = std::numeric_limits<double>::infinity();
    for (const auto& b : boundary) dmin = std::min(dmin, (b - c).squaredNorm());
    if (std::sqrt(dmin) < border_margin_m) continue;
    const double a = surface.face_area(f);
    total += a;
    const auto k = key(c);
    bool hit = false;
    for (long dx = -1; dx <= 1 && !hit; ++dx)
      for (long dy = -1; dy <= 1 && !hit; ++dy)
        for (long dz = -1; dz <= 1 && !hit; ++dz) {
          auto it = grid.find({k[0] + dx, k[1] + dy, k[2] + dz});
          if (it == grid.end()) continue;
          for (std::size_t i : it->second) {
            const auto& w = path.waypoints[i];
            const Eigen::Matrix3d R = w.orientation.toRotationMatrix();
            const Eigen::Vector3d d = c - w.position;
            if (std::abs(d.dot(R.col(0))) <= 0.5 * width_m && std::abs(d.dot(R.col(1))) <= half_b &&
                std::abs(d.dot(R.col(2))) <= 0.02) {
              hit = true;
              break;
            }
          }
        }
    if (hit) covered += a;
  }
  return total > 0 ? covered / total : 0.0;
}

nlohmann::json path_json(const std::vector<Leg>& legs, const TransducerPath& path, const nlohmann::json& inputs) {
  nlohmann::json j;
  j["format"] = "robus-path";
  j["format_version"] = "1.0";
  j["frame"] = "phantom";
  j["conventions"] = {{"orientation", "unit quaternion w,x,y,z of the probe frame: x = t (array), y = b (short axis), z = n (toward the tail)"},
                      {"force", "desired contact force magnitude (N), applied along -n"},
                      {"units", "m, s, N"}};
  j["inputs"] = inputs;
  nlohmann::json jl = nlohmann::json::array();
  for (std::size_t i = 0; i < legs.size(); ++i) {
    const auto& l = legs[i];
    nlohmann::json e = {{"index", i},
                        {"kind", l.kind == Leg::Kind::kLateral ? "lateral" : "connecting"},
                        {"from_vertex", l.from_vertex},
                        {"to_vertex", l.to_vertex},
                        {"length_m", l.path.length_m},
                        {"dijkstra_length_m", l.path.dijkstra_length_m},
                        {"converged", l.path.converged}};
    if (i < path.leg_waypoints.size())
      e["waypoints"] = {path.leg_waypoints[i].first, path.leg_waypoints[i].second};
    jl.push_back(e);
  }
  j["legs"] = jl;
  nlohmann::json wp = nlohmann::json::array();
  for (const auto& w : path.waypoints)
    wp.push_back({{"t_s", w.t_s},
                  {"position_m", {w.position.x(), w.position.y(), w.position.z()}},
                  {"orientation_wxyz", {w.orientation.w(), w.orientation.x(), w.orientation.y(), w.orientation.z()}},
                  {"force_N", w.force_N},
                  {"leg", w.leg}});
  j["waypoints"] = wp;
  j["length_m"] = path.length_m;
  j["duration_s"] = path.duration_s;
  return j;
}

}  // namespace robus::plan
