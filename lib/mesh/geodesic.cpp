// FlipOut geodesics on a signpost intrinsic triangulation. See geodesic.h for the method.
//
// Halfedge layout: edge e owns halfedges 2e and 2e+1 (twin(h) == h ^ 1). A halfedge whose face
// is -1 is a boundary halfedge (outside of the surface); boundary edges are never flipped, so
// their halfedges never change. An edge flip keeps the edge (and halfedge) ids and rotates the
// edge inside its two faces, so paths stored as halfedge ids stay valid as long as none of
// their edges is flipped (which the path bookkeeping forbids).
//
// Signposts: sp[h] is the direction of halfedge h at its tail v, as an angle in [0, theta(v))
// (interior v, modulo theta) or [0, theta(v)] (boundary v; 0 is the first boundary edge, CCW),
// measured in true radians, so the CCW angle between two halfedges at v is a difference of
// signposts. The input mesh keeps its own (fixed) copy for tracing intrinsic edges.
#include "mesh/geodesic.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Geometry>

namespace robus::mesh {
namespace detail {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Interior angle between sides a and b of a triangle whose third side is c (half-angle form,
// accurate for thin triangles).
inline double angle_from_lengths(double a, double b, double c) {
  const double s = 0.5 * (a + b + c);
  const double num = std::max(0.0, (s - a) * (s - b));
  const double den = std::max(0.0, s * (s - c));
  return 2.0 * std::atan2(std::sqrt(num), std::sqrt(den));
}

}  // namespace

struct Tri {
  int nv = 0;
  int ne = 0;
  int nf = 0;
  std::vector<int> next;      // per halfedge; -1 for boundary halfedges
  std::vector<int> vert;      // tail vertex per halfedge
  std::vector<int> face;      // face per halfedge, -1 boundary
  std::vector<double> len;    // per edge
  std::vector<double> sp;     // signpost per halfedge
  std::vector<double> ang;    // corner angle at the tail of each interior halfedge (cached)
  std::vector<int> vhe;       // per vertex: an outgoing halfedge (the first CCW one on the boundary)
  std::vector<double> theta;  // per vertex: angle sum
  std::vector<char> vbound;   // per vertex: on the boundary

  static int twin(int h) { return h ^ 1; }
  int tip(int h) const { return vert[h ^ 1]; }
  int prev(int h) const { return next[next[h]]; }
  int rot_ccw(int h) const { return prev(h) ^ 1; }  // requires face[h] != -1
  double length(int h) const { return len[h >> 1]; }
  // Corner angle at the tail of h inside face(h).
  double corner(int h) const { return ang[h]; }
  double compute_corner(int h) const {
    const int n = next[h];
    return angle_from_lengths(len[h >> 1], len[next[n] >> 1], len[n >> 1]);
  }
  void update_face_corners(int h) {
    const int n = next[h], p = next[n];
    ang[h] = compute_corner(h);
    ang[n] = compute_corner(n);
    ang[p] = std::max(0.0, kPi - ang[h] - ang[n]);
  }
  // CCW angle at vertex v from halfedge h1 to halfedge h2 (both leaving v); +inf when the
  // sweep would cross the boundary.
  double ccw(int v, int h1, int h2) const {
    double d = sp[h2] - sp[h1];
    if (vbound[v]) return d >= 0.0 ? d : kInf;
    if (d < 0.0) d += theta[v];
    return d;
  }
};

namespace {

[[noreturn]] void bad(const std::string& what) {
  throw std::invalid_argument("robus::mesh geodesic: " + what);
}

void build_tri(const SurfaceMesh& mesh, Tri& T) {
  const int nv = static_cast<int>(mesh.vertices.size());
  const int nf = static_cast<int>(mesh.triangles.size());
  if (nv == 0 || nf == 0) bad("empty mesh");
  for (int i = 0; i < nv; ++i) {
    if (!mesh.vertices[i].allFinite()) bad("vertex " + std::to_string(i) + " is not finite");
  }
  const int nfh = 3 * nf;
  std::vector<int> ftail(nfh), ftip(nfh);
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3i& t = mesh.triangles[f];
    for (int i = 0; i < 3; ++i) {
      if (t[i] < 0 || t[i] >= nv) {
        bad("triangle " + std::to_string(f) + " has vertex index " + std::to_string(t[i]) +
            " out of range [0, " + std::to_string(nv) + ")");
      }
    }
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      bad("triangle " + std::to_string(f) + " repeats a vertex");
    }
    const Eigen::Vector3d& p0 = mesh.vertices[t[0]];
    const Eigen::Vector3d& p1 = mesh.vertices[t[1]];
    const Eigen::Vector3d& p2 = mesh.vertices[t[2]];
    const double l2 = std::max({(p1 - p0).squaredNorm(), (p2 - p1).squaredNorm(),
                                (p0 - p2).squaredNorm()});
    const double area2 = (p1 - p0).cross(p2 - p0).norm();
    if (!(area2 > 1e-12 * l2)) bad("triangle " + std::to_string(f) + " is degenerate (zero area)");
    for (int i = 0; i < 3; ++i) {
      ftail[3 * f + i] = t[i];
      ftip[3 * f + i] = t[(i + 1) % 3];
    }
  }
  // Bucket face halfedges by tail vertex.
  std::vector<int> off(nv + 1, 0), bucket(nfh);
  for (int h = 0; h < nfh; ++h) ++off[ftail[h] + 1];
  for (int v = 0; v < nv; ++v) off[v + 1] += off[v];
  {
    std::vector<int> fill(off.begin(), off.end() - 1);
    for (int h = 0; h < nfh; ++h) bucket[fill[ftail[h]]++] = h;
  }
  // Duplicate directed edges: non-manifold edge or inconsistent orientation.
  for (int v = 0; v < nv; ++v) {
    for (int i = off[v]; i < off[v + 1]; ++i) {
      for (int j = i + 1; j < off[v + 1]; ++j) {
        if (ftip[bucket[i]] == ftip[bucket[j]]) {
          bad("edge (" + std::to_string(v) + ", " + std::to_string(ftip[bucket[i]]) +
              ") is non-manifold or its triangles are inconsistently oriented");
        }
      }
    }
  }
  std::vector<int> ftwin(nfh, -1);
  for (int h = 0; h < nfh; ++h) {
    const int u = ftail[h], w = ftip[h];
    for (int i = off[w]; i < off[w + 1]; ++i) {
      if (ftip[bucket[i]] == u) {
        ftwin[h] = bucket[i];
        break;
      }
    }
  }
  std::vector<int> he_of(nfh, -1);
  int ne = 0;
  for (int h = 0; h < nfh; ++h) {
    if (he_of[h] != -1) continue;
    he_of[h] = 2 * ne;
    if (ftwin[h] != -1) he_of[ftwin[h]] = 2 * ne + 1;
    ++ne;
  }
  T.nv = nv;
  T.ne = ne;
  T.nf = nf;
  T.next.assign(2 * ne, -1);
  T.vert.assign(2 * ne, -1);
  T.face.assign(2 * ne, -1);
  T.len.assign(ne, 0.0);
  T.sp.assign(2 * ne, 0.0);
  T.ang.assign(2 * ne, 0.0);
  T.vhe.assign(nv, -1);
  T.theta.assign(nv, 0.0);
  T.vbound.assign(nv, 0);
  for (int h = 0; h < nfh; ++h) {
    const int H = he_of[h];
    const int f = h / 3;
    T.next[H] = he_of[3 * f + (h % 3 + 1) % 3];
    T.vert[H] = ftail[h];
    T.face[H] = f;
    if (ftwin[h] == -1) T.vert[H ^ 1] = ftip[h];  // boundary halfedge
    if ((H & 1) == 0) {
      T.len[H >> 1] = (mesh.vertices[ftip[h]] - mesh.vertices[ftail[h]]).norm();
    }
  }
  for (int H = 0; H < 2 * ne; ++H) {
    if (T.face[H] != -1) T.ang[H] = T.compute_corner(H);
  }
  std::vector<int> nboundary_out(nv, 0);
  for (int v = 0; v < nv; ++v) {
    if (off[v + 1] > off[v]) T.vhe[v] = he_of[bucket[off[v]]];
  }
  for (int H = 0; H < 2 * ne; ++H) {
    if (T.face[H] == -1) {
      const int first = H ^ 1;  // interior halfedge leaving the vertex where the boundary starts
      const int v = T.vert[first];
      T.vhe[v] = first;
      T.vbound[v] = 1;
      ++nboundary_out[v];
    }
  }
  for (int v = 0; v < nv; ++v) {
    if (T.vhe[v] == -1) continue;
    if (nboundary_out[v] > 1) {
      bad("vertex " + std::to_string(v) + " is non-manifold (several boundary fans)");
    }
    const int expected = off[v + 1] - off[v] + (T.vbound[v] ? 1 : 0);
    int count = 0;
    double acc = 0.0;
    const int h0 = T.vhe[v];
    int h = h0;
    while (true) {
      T.sp[h] = acc;
      ++count;
      if (T.face[h] == -1 || count > expected) break;
      acc += T.corner(h);
      h = T.rot_ccw(h);
      if (h == h0) break;
    }
    if (count != expected) {
      bad("vertex " + std::to_string(v) + " is non-manifold (its triangles form several fans)");
    }
    T.theta[v] = acc;
  }
}

struct Node {
  int he = -1;
  int prev = -1;
  int next = -1;
  int path = -1;
  bool alive = false;
};

struct PathRec {
  int from = -1;
  int to = -1;
  int head = -1;
  int tail = -1;
  double dijkstra_len = 0.0;
  int flips = 0;
  bool converged = false;
};

}  // namespace

struct Network {
  std::vector<Eigen::Vector3d> V;
  Tri in;  // input mesh (fixed), for tracing
  Tri T;   // intrinsic triangulation
  std::vector<char> orig;  // per edge: still the input edge
  std::vector<int> usage;  // per edge: number of path segments on it
  // Dijkstra graph (CSR over T), rebuilt when T changed.
  bool csr_valid = false;
  std::vector<int> adj_off, adj_he, adj_tip;
  std::vector<double> adj_len;
  std::vector<double> g;
  std::vector<int> parent;
  std::vector<uint32_t> seen, closed;
  uint32_t stamp = 0;
  std::vector<std::pair<double, int>> heap;
  // Paths
  std::vector<Node> nodes;
  std::vector<PathRec> paths;
  long total_flips = 0;

  void build_csr();
  std::vector<int> edge_path(int from, int to, double* length);
  bool flip_valid(int e, double eps) const;
  void flip(int e);
  int new_node(int he, int path);
  void joint_angles(int n, double& left, double& right) const;
  // Returns: 0 nothing to do, 1 path changed, 2 blocked.
  int flip_out(int n, double eps, long flip_budget, std::vector<int>& touched, int& flips);
  void trace(int h, GeodesicPath& out) const;
};

void Network::build_csr() {
  const int nv = T.nv;
  const int nh = 2 * T.ne;
  adj_off.assign(nv + 1, 0);
  for (int h = 0; h < nh; ++h) ++adj_off[T.vert[h] + 1];
  for (int v = 0; v < nv; ++v) adj_off[v + 1] += adj_off[v];
  adj_he.resize(nh);
  adj_tip.resize(nh);
  adj_len.resize(nh);
  std::vector<int> fill(adj_off.begin(), adj_off.end() - 1);
  for (int h = 0; h < nh; ++h) {
    const int k = fill[T.vert[h]]++;
    adj_he[k] = h;
    adj_tip[k] = T.tip(h);
    adj_len[k] = T.len[h >> 1];
  }
  if (static_cast<int>(g.size()) != nv) {
    g.assign(nv, 0.0);
    parent.assign(nv, -1);
    seen.assign(nv, 0);
    closed.assign(nv, 0);
  }
  csr_valid = true;
}

// A* over the edges of T with the Euclidean distance to the target as heuristic. Every edge of
// T is at least as long as the chord between its ends, so the heuristic is consistent and the
// result is the exact shortest edge path.
std::vector<int> Network::edge_path(int from, int to, double* length) {
  if (!csr_valid) build_csr();
  std::vector<int> out;
  *length = 0.0;
  if (from == to) return out;
  if (++stamp == 0) {  // wrapped: clear the stamps
    std::fill(seen.begin(), seen.end(), 0);
    std::fill(closed.begin(), closed.end(), 0);
    stamp = 1;
  }
  const Eigen::Vector3d target = V[to];
  const auto cmp = [](const std::pair<double, int>& a, const std::pair<double, int>& b) {
    return a.first > b.first;
  };
  heap.clear();
  g[from] = 0.0;
  seen[from] = stamp;
  parent[from] = -1;
  heap.emplace_back((V[from] - target).norm(), from);
  bool found = false;
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), cmp);
    const int u = heap.back().second;
    heap.pop_back();
    if (closed[u] == stamp) continue;
    closed[u] = stamp;
    if (u == to) {
      found = true;
      break;
    }
    const double gu = g[u];
    for (int k = adj_off[u]; k < adj_off[u + 1]; ++k) {
      const int w = adj_tip[k];
      if (closed[w] == stamp) continue;
      const double ng = gu + adj_len[k];
      if (seen[w] != stamp || ng < g[w]) {
        seen[w] = stamp;
        g[w] = ng;
        parent[w] = adj_he[k];
        heap.emplace_back(ng + (V[w] - target).norm(), w);
        std::push_heap(heap.begin(), heap.end(), cmp);
      }
    }
  }
  if (!found) {
    throw std::invalid_argument("robus::mesh geodesic: vertices " + std::to_string(from) +
                                " and " + std::to_string(to) + " are not connected");
  }
  *length = g[to];
  for (int v = to; v != from;) {
    const int h = parent[v];
    out.push_back(h);
    v = T.vert[h];
  }
  std::reverse(out.begin(), out.end());
  return out;
}

bool Network::flip_valid(int e, double eps) const {
  const int h = 2 * e, t = 2 * e + 1;
  if (T.next[h] == -1 || T.next[t] == -1) return false;
  const int h1 = T.next[h], t1 = T.next[t];
  const int d = T.vert[T.next[h1]], b = T.vert[T.next[t1]];
  if (b == d) return false;  // would make a self-loop
  const double at_a = T.corner(h) + T.corner(t1);
  const double at_c = T.corner(t) + T.corner(h1);
  return at_a < kPi - eps && at_c < kPi - eps;
}

void Network::flip(int e) {
  const int h = 2 * e, t = 2 * e + 1;
  const int h1 = T.next[h], h2 = T.next[h1];
  const int t1 = T.next[t], t2 = T.next[t1];
  const int a = T.vert[h], c = T.vert[t], d = T.vert[h2], b = T.vert[t2];
  const double l_da = T.length(h2), l_ab = T.length(t1);
  // Lay the quad out with a at the origin and c on +x; d above, b below.
  const double th_d = T.ang[h];
  const double th_b = T.ang[t1];
  const double dx = l_da * std::cos(th_d) - l_ab * std::cos(th_b);
  const double dy = l_da * std::sin(th_d) + l_ab * std::sin(th_b);
  const double l_bd = std::hypot(dx, dy);
  // New faces: f0 = (d, b, c) with h: d->b, f1 = (b, d, a) with t: b->d.
  T.next[h] = t2;
  T.next[t2] = h1;
  T.next[h1] = h;
  T.next[t] = h2;
  T.next[h2] = t1;
  T.next[t1] = t;
  T.vert[h] = d;
  T.vert[t] = b;
  if (T.vhe[a] == h) T.vhe[a] = t1;
  if (T.vhe[c] == t) T.vhe[c] = h1;
  T.len[e] = l_bd;
  T.update_face_corners(h);
  T.update_face_corners(t);
  const auto wrap = [this](int v, double s) {
    if (T.vbound[v]) return std::min(s, T.theta[v]);
    return s >= T.theta[v] ? s - T.theta[v] : s;
  };
  T.sp[t] = wrap(b, T.sp[t2] + T.corner(t2));
  T.sp[h] = wrap(d, T.sp[h2] + T.corner(h2));
  orig[e] = 0;
  csr_valid = false;
  ++total_flips;
}

int Network::new_node(int he, int path) {
  Node n;
  n.he = he;
  n.path = path;
  n.alive = true;
  nodes.push_back(n);
  ++usage[he >> 1];
  return static_cast<int>(nodes.size()) - 1;
}

// Angles at the joint between node n (a->b) and its successor (b->c): left is swept CCW from
// b->c to b->a, right from b->a to b->c.
void Network::joint_angles(int n, double& left, double& right) const {
  const int hin = nodes[n].he;
  const int hout = nodes[nodes[n].next].he;
  const int ba = hin ^ 1;
  const int b = T.vert[hout];
  left = T.ccw(b, hout, ba);
  right = T.ccw(b, ba, hout);
}

int Network::flip_out(int n, double eps, long flip_budget, std::vector<int>& touched,
                      int& flips) {
  const int m = nodes[n].next;
  const int pid = nodes[n].path;
  const int hin = nodes[n].he, hout = nodes[m].he;
  const int ba = hin ^ 1;
  PathRec& P = paths[pid];
  touched.clear();
  if (ba == hout) {
    // The path goes a -> b -> a: drop both segments.
    const int p = nodes[n].prev, q = nodes[m].next;
    nodes[n].alive = nodes[m].alive = false;
    --usage[hin >> 1];
    --usage[hout >> 1];
    if (p != -1) nodes[p].next = q; else P.head = q;
    if (q != -1) nodes[q].prev = p; else P.tail = p;
    if (p != -1) touched.push_back(p);
    return 1;
  }
  double left, right;
  joint_angles(n, left, right);
  const bool use_right = right <= left;
  if (std::min(left, right) >= kPi - eps) return 0;
  const int hs = use_right ? ba : hout;
  const int he = use_right ? hout : ba;
  // The wedge must not hold an edge of any path.
  {
    int h = hs;
    int guard = 0;
    while (true) {
      if (T.next[h] == -1) return 2;
      h = T.rot_ccw(h);
      if (h == he) break;
      if (usage[h >> 1] > 0 || ++guard > 1000000) return 2;
    }
  }
  // Flip wedge edges b-s whose angle at s (inside the wedge) is < pi.
  bool stuck = false;
  while (true) {
    bool flipped = false;
    bool pending = false;
    for (int h = T.rot_ccw(hs); h != he; h = T.rot_ccw(h)) {
      const double at_s = T.corner(T.next[h]) + T.corner(h ^ 1);
      if (at_s < kPi - eps) {
        if (flips >= flip_budget) return 2;
        if (flip_valid(h >> 1, eps)) {
          flip(h >> 1);
          ++flips;
          flipped = true;
          break;
        }
        pending = true;
      }
    }
    if (!flipped) {
      stuck = pending;
      break;
    }
  }
  if (stuck) return 2;
  // New path segment: the outer edges of the remaining wedge triangles.
  std::vector<int> fan;
  for (int h = hs; h != he; h = T.rot_ccw(h)) fan.push_back(T.next[h]);
  std::vector<int> seg;
  seg.reserve(fan.size());
  if (use_right) {
    seg = fan;
  } else {
    for (auto it = fan.rbegin(); it != fan.rend(); ++it) seg.push_back(*it ^ 1);
  }
  const int p = nodes[n].prev, q = nodes[m].next;
  nodes[n].alive = nodes[m].alive = false;
  --usage[hin >> 1];
  --usage[hout >> 1];
  int last = p;
  for (int he2 : seg) {
    const int k = new_node(he2, pid);
    nodes[k].prev = last;
    if (last != -1) nodes[last].next = k; else P.head = k;
    last = k;
    touched.push_back(k);
  }
  nodes[last].next = q;
  if (q != -1) nodes[q].prev = last; else P.tail = last;
  if (p != -1) touched.push_back(p);
  return 1;
}

// Appends the trace of intrinsic halfedge h (from its tail to its tip) over the input mesh:
// every input edge crossing and finally the tip vertex.
void Network::trace(int h, GeodesicPath& out) const {
  const int v = T.vert[h];
  const int w = T.tip(h);
  const auto push_vertex = [&](int face) {
    SurfacePoint sp;
    sp.type = SurfacePoint::Type::Vertex;
    sp.v0 = sp.v1 = w;
    out.points.push_back(V[w]);
    out.surface_points.push_back(sp);
    out.segment_faces.push_back(face);
  };
  if (orig[h >> 1]) {
    push_vertex(in.face[h] != -1 ? in.face[h] : in.face[h ^ 1]);
    return;
  }
  const double L = T.len[h >> 1];
  const double phi = T.sp[h];
  // Input corner at v holding the direction phi.
  // (Input signposts are recomputed by walking the fan from the same reference halfedge and
  // with the same arithmetic as in build_tri, so they match the intrinsic ones bit for bit.)
  int g = -1;
  double g_sp = 0.0, c0 = 0.0;
  {
    const int h0 = in.vhe[v];
    int k = h0;
    double acc = 0.0;
    while (true) {
      if (in.face[k] == -1) break;
      const double c = in.compute_corner(k);
      if (g == -1 || acc <= phi) {
        g = k;
        g_sp = acc;
        c0 = c;
      }
      acc += c;
      k = in.rot_ccw(k);
      if (k == h0) break;
    }
  }
  const double alpha = std::clamp(phi - g_sp, 0.0, c0);
  const Eigen::Vector2d d(std::cos(alpha), std::sin(alpha));
  const auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() * b.y() - a.y() * b.x();
  };
  // Positions (in the unfolded plane) of the tail and tip of the exit candidate edges.
  int f = in.face[g];
  Eigen::Vector2d Px(in.length(g), 0.0);
  Eigen::Vector2d Py = in.length(in.prev(g)) * Eigen::Vector2d(std::cos(c0), std::sin(c0));
  int exit_he = in.next[g];  // x -> y
  Eigen::Vector2d A = Px, B = Py;
  const double tol = 1e-9 * L;
  for (int steps = 0; steps < 10 * in.nf + 10; ++steps) {
    const Eigen::Vector2d e = B - A;
    const double den = cross(d, e);
    double tau = kInf, s = 0.0;
    if (std::abs(den) > 0.0) {
      tau = cross(A, e) / den;  // ray origin at (0,0)
      s = cross(A, d) / den;
    }
    if (!(tau < L - tol)) break;  // ends inside this face (at the tip vertex)
    s = std::clamp(s, 0.0, 1.0);
    const int a = in.vert[exit_he], b = in.tip(exit_he);
    SurfacePoint sp;
    sp.type = SurfacePoint::Type::Edge;
    sp.v0 = a;
    sp.v1 = b;
    sp.t = s;
    out.points.push_back((1.0 - s) * V[a] + s * V[b]);
    out.surface_points.push_back(sp);
    out.segment_faces.push_back(f);
    const int kin = exit_he ^ 1;
    if (in.face[kin] == -1) break;  // numerical failure: left the surface
    f = in.face[kin];
    // kin runs b -> a; the third vertex lies on its left.
    const Eigen::Vector2d U1 = B, U2 = A;
    const Eigen::Vector2d ex = (U2 - U1).normalized();
    const Eigen::Vector2d ey(-ex.y(), ex.x());
    const double l12 = in.length(kin);
    const double l1w = in.length(in.prev(kin));
    const double l2w = in.length(in.next[kin]);
    const double th = angle_from_lengths(l12, l1w, l2w);
    const Eigen::Vector2d W = U1 + l1w * (std::cos(th) * ex + std::sin(th) * ey);
    if (cross(d, W) > 0.0) {  // W left of the ray: leave through U2 -> W
      exit_he = in.next[kin];
      A = U2;
      B = W;
    } else {  // leave through W -> U1
      exit_he = in.prev(kin);
      A = W;
      B = U1;
    }
  }
  push_vertex(f);
}

}  // namespace detail

using detail::Network;

GeodesicNetwork::GeodesicNetwork(const SurfaceMesh& mesh) : net_(std::make_unique<Network>()) {
  Network& N = *net_;
  detail::build_tri(mesh, N.T);
  // The tracer needs the fixed input connectivity and lengths only; the intrinsic copy does
  // not need face ids (boundary halfedges are those with next == -1).
  N.in.nv = N.T.nv;
  N.in.ne = N.T.ne;
  N.in.nf = N.T.nf;
  N.in.next = N.T.next;
  N.in.vert = N.T.vert;
  N.in.len = N.T.len;
  N.in.vhe = N.T.vhe;
  N.in.face = std::move(N.T.face);
  N.T.face = {};
  N.V = mesh.vertices;
  N.orig.assign(N.T.ne, 1);
  N.usage.assign(N.T.ne, 0);
}

GeodesicNetwork::~GeodesicNetwork() = default;
GeodesicNetwork::GeodesicNetwork(GeodesicNetwork&&) noexcept = default;
GeodesicNetwork& GeodesicNetwork::operator=(GeodesicNetwork&&) noexcept = default;

int GeodesicNetwork::add_path(int from_vertex, int to_vertex) {
  Network& N = *net_;
  for (int v : {from_vertex, to_vertex}) {
    if (v < 0 || v >= N.T.nv) {
      throw std::invalid_argument("robus::mesh geodesic: vertex " + std::to_string(v) +
                                  " out of range [0, " + std::to_string(N.T.nv) + ")");
    }
    if (N.T.vhe[v] == -1 && from_vertex != to_vertex) {
      throw std::invalid_argument("robus::mesh geodesic: vertex " + std::to_string(v) +
                                  " is not part of any triangle");
    }
  }
  double length = 0.0;
  const std::vector<int> hes = N.edge_path(from_vertex, to_vertex, &length);
  const int pid = static_cast<int>(N.paths.size());
  detail::PathRec P;
  P.from = from_vertex;
  P.to = to_vertex;
  P.dijkstra_len = length;
  P.converged = hes.size() <= 1;
  N.paths.push_back(P);
  int last = -1;
  for (int h : hes) {
    const int k = N.new_node(h, pid);
    N.nodes[k].prev = last;
    if (last != -1) N.nodes[last].next = k; else N.paths[pid].head = k;
    last = k;
  }
  N.paths[pid].tail = last;
  return pid;
}

void GeodesicNetwork::shorten(const GeodesicOptions& options) {
  Network& N = *net_;
  const double eps = options.angle_eps;
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> pq;
  std::vector<int> touched;
  long flips = 0;
  long iterations = 0;
  bool capped = false;
  const auto push_joint = [&](int n) {
    if (n < 0 || !N.nodes[n].alive || N.nodes[n].next == -1) return;
    double l, r;
    N.joint_angles(n, l, r);
    const double m = std::min(l, r);
    if (m < detail::kPi - eps) pq.emplace(m, n);
  };
  bool progress = true;
  while (progress && !capped) {
    progress = false;
    for (const auto& P : N.paths) {
      for (int n = P.head; n != -1; n = N.nodes[n].next) push_joint(n);
    }
    while (!pq.empty()) {
      const int n = pq.top().second;
      pq.pop();
      if (!N.nodes[n].alive || N.nodes[n].next == -1) continue;
      if (flips >= options.max_flips || iterations >= options.max_iterations) {
        capped = true;
        break;
      }
      const int pid = N.nodes[n].path;
      int f = 0;
      const int status =
          N.flip_out(n, eps, options.max_flips - flips, touched, f);
      flips += f;
      N.paths[pid].flips += f;
      if (status == 0) continue;
      ++iterations;
      if (status == 1) {
        progress = true;
        for (int k : touched) push_joint(k);
      }
    }
  }
  for (auto& P : N.paths) {
    bool ok = true;
    for (int n = P.head; n != -1 && ok; n = N.nodes[n].next) {
      if (N.nodes[n].next == -1) break;
      double l, r;
      N.joint_angles(n, l, r);
      if (std::min(l, r) < detail::kPi - eps) ok = false;
    }
    P.converged = ok;
  }
}

int GeodesicNetwork::num_paths() const { return static_cast<int>(net_->paths.size()); }

long GeodesicNetwork::total_flips() const { return net_->total_flips; }

GeodesicPath GeodesicNetwork::path(int id) const {
  const Network& N = *net_;
  if (id < 0 || id >= static_cast<int>(N.paths.size())) {
    throw std::out_of_range("robus::mesh geodesic: no path " + std::to_string(id));
  }
  const detail::PathRec& P = N.paths[id];
  GeodesicPath out;
  out.dijkstra_length_m = P.dijkstra_len;
  out.flips = P.flips;
  out.converged = P.converged;
  SurfacePoint s0;
  s0.type = SurfacePoint::Type::Vertex;
  s0.v0 = s0.v1 = P.from;
  out.points.push_back(N.V[P.from]);
  out.surface_points.push_back(s0);
  out.path_vertices.push_back(P.from);
  double len = 0.0;
  for (int n = P.head; n != -1; n = N.nodes[n].next) {
    const int h = N.nodes[n].he;
    len += N.T.len[h >> 1];
    N.trace(h, out);
    out.path_vertices.push_back(N.T.tip(h));
  }
  out.length_m = len;
  return out;
}

GeodesicPath geodesic(const SurfaceMesh& mesh, int from_vertex, int to_vertex,
                      const GeodesicOptions& options) {
  GeodesicNetwork net(mesh);
  const int id = net.add_path(from_vertex, to_vertex);
  net.shorten(options);
  return net.path(id);
}

}  // namespace robus::mesh
