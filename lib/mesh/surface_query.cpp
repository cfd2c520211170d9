#include "mesh/surface_query.h"

#include "io/mesh_io.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace robus::mesh {

Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                          Eigen::Vector3d* bary) {
  // Voronoi-region walk (Ericson, Real-Time Collision Detection, 5.1.5).
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) { *bary = {1, 0, 0}; return a; }
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) { *bary = {0, 1, 0}; return b; }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    *bary = {1 - v, v, 0};
    return a + v * ab;
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) { *bary = {0, 0, 1}; return c; }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    *bary = {1 - w, 0, w};
    return a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    *bary = {0, 1 - w, w};
    return b + w * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  *bary = {1 - v - w, v, w};
  return a + ab * v + ac * w;
}

MeshSurface::MeshSurface(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles,
                         std::vector<Eigen::Vector3d> normals)
    : v_(std::move(vertices)), t_(std::move(triangles)), n_(std::move(normals)) {
  if (t_.empty()) throw std::invalid_argument("mesh has no triangles");
  for (const auto& t : t_)
    for (int k = 0; k < 3; ++k)
      if (t[k] < 0 || t[k] >= static_cast<int>(v_.size()))
        throw std::invalid_argument("triangle references a vertex out of range");
  if (n_.size() != v_.size()) n_ = io::vertex_normals(v_, t_);
}

void MeshSurface::ensure_hierarchy() const {
  std::call_once(built_, [this] {
    order_.resize(t_.size());
    std::iota(order_.begin(), order_.end(), 0);
    nodes_.reserve(2 * t_.size() / 4 + 1);
    build(0, static_cast<int>(t_.size()));
  });
}

Eigen::Vector3d MeshSurface::barycentric(int f, const Eigen::Vector3d& p) const {
  const auto& t = t_[static_cast<std::size_t>(f)];
  const Eigen::Vector3d a = v_[t[0]], e0 = v_[t[1]] - a, e1 = v_[t[2]] - a, d = p - a;
  const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1), d20 = d.dot(e0), d21 = d.dot(e1);
  const double den = d00 * d11 - d01 * d01;
  if (den <= 0) return {1.0, 0.0, 0.0};
  const double v = (d11 * d20 - d01 * d21) / den, w = (d00 * d21 - d01 * d20) / den;
  return {1.0 - v - w, v, w};
}

int MeshSurface::build(int begin, int end) const {
  Node node;
  node.lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  node.hi = -node.lo;
  for (int i = begin; i < end; ++i)
    for (int k = 0; k < 3; ++k) {
      node.lo = node.lo.cwiseMin(v_[t_[order_[i]][k]]);
      node.hi = node.hi.cwiseMax(v_[t_[order_[i]][k]]);
    }
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back(node);
  if (end - begin <= 4) {
    nodes_[id].begin = begin;
    nodes_[id].end = end;
    return id;
  }
  int axis;
  (node.hi - node.lo).maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  auto centroid = [&](int f) { return (v_[t_[f][0]][axis] + v_[t_[f][1]][axis] + v_[t_[f][2]][axis]); };
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](int a, int b) { return centroid(a) < centroid(b); });
  const int l = build(begin, mid);
  const int r = build(mid, end);
  nodes_[id].left = l;
  nodes_[id].right = r;
  return id;
}

namespace {
double box_distance2(const Eigen::Vector3d& q, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const Eigen::Vector3d d = (lo - q).cwiseMax(Eigen::Vector3d::Zero()).cwiseMax(q - hi);
  return d.squaredNorm();
}
}  // namespace

void MeshSurface::search(int id, const Eigen::Vector3d& q, ClosestPoint& best) const {
  const Node& n = nodes_[static_cast<std::size_t>(id)];
  if (n.left < 0) {
    for (int i = n.begin; i < n.end; ++i) {
      const int f = order_[static_cast<std::size_t>(i)];
      Eigen::Vector3d bary;
      const Eigen::Vector3d p = closest_point_on_triangle(q, v_[t_[f][0]], v_[t_[f][1]], v_[t_[f][2]], &bary);
      const double d2 = (p - q).squaredNorm();
      if (d2 < best.distance) {
        best.distance = d2;
        best.face = f;
        best.barycentric = bary;
        best.position = p;
      }
    }
    return;
  }
  const double dl = box_distance2(q, nodes_[n.left].lo, nodes_[n.left].hi);
  const double dr = box_distance2(q, nodes_[n.right].lo, nodes_[n.right].hi);
  const int first = dl <= dr ? n.left : n.right, second = dl <= dr ? n.right : n.left;
  const double d_first = std::min(dl, dr), d_second = std::max(dl, dr);
  if (d_first < best.distance) search(first, q, best);
  if (d_second < best.distance) search(second, q, best);
}

ClosestPoint MeshSurface::closest_point(const Eigen::Vector3d& q) const {
  ensure_hierarchy();
  ClosestPoint best;
  best.distance = std::numeric_limits<double>::infinity();  // squared during the search
  search(0, q, best);
  best.distance = std::sqrt(best.distance);
  return best;
}

Eigen::Vector3d MeshSurface::position(int f, const Eigen::Vector3d& b) const {
  const auto& t = t_[static_cast<std::size_t>(f)];
  return b[0] * v_[t[0]] + b[1] * v_[t[1]] + b[2] * v_[t[2]];
}

Eigen::Vector3d MeshSurface::normal(int f, const Eigen::Vector3d& b) const {
  const auto& t = t_[static_cast<std::size_t>(f)];
  return (b[0] * n_[t[0]] + b[1] * n_[t[1]] + b[2] * n_[t[2]]).normalized();
}

double MeshSurface::face_area(int f) const {
  const auto& t = t_[static_cast<std::size_t>(f)];
  return 0.5 * (v_[t[1]] - v_[t[0]]).cross(v_[t[2]] - v_[t[0]]).norm();
}

double MeshSurface::area() const {
  double a = 0.0;
  for (int f = 0; f < static_cast<int>(t_.size()); ++f) a += face_area(f);
  return a;
}

}  // namespace robus::mesh
