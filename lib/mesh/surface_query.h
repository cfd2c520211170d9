#pragma once
// Queries on a triangle mesh surface, as the paper uses its mesh: the closest point on the
// surface to a query point (through a bounding-volume hierarchy), and the position and normal
// anywhere on a face interpolated from its vertices with barycentric coordinates.
#include <Eigen/Core>
#include <mutex>
#include <vector>

namespace robus::mesh {

struct ClosestPoint {
  int face = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();  // weights of the face's 3 vertices
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double distance = 0.0;                                  // from the query point
};

class MeshSurface {
 public:
  // `normals` are per-vertex unit normals (computed area-weighted when empty).
  MeshSurface(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles,
              std::vector<Eigen::Vector3d> normals = {});

  ClosestPoint closest_point(const Eigen::Vector3d& query) const;
  // Position and unit normal at barycentric coordinates of a face.
  Eigen::Vector3d position(int face, const Eigen::Vector3d& barycentric) const;
  Eigen::Vector3d normal(int face, const Eigen::Vector3d& barycentric) const;

  const std::vector<Eigen::Vector3d>& vertices() const { return v_; }
  const std::vector<Eigen::Vector3i>& triangles() const { return t_; }
  const std::vector<Eigen::Vector3d>& normals() const { return n_; }
  double area() const;
  double face_area(int face) const;
  // Barycentric coordinates of the projection of p onto the plane of a face.
  Eigen::Vector3d barycentric(int face, const Eigen::Vector3d& p) const;

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int left = -1, right = -1;  // children, or -1 for a leaf
    int begin = 0, end = 0;     // range in order_ for leaves
  };
  int build(int begin, int end) const;
  void search(int node, const Eigen::Vector3d& q, ClosestPoint& best) const;

  std::vector<Eigen::Vector3d> v_;
  std::vector<Eigen::Vector3i> t_;
  std::vector<Eigen::Vector3d> n_;
  // The hierarchy is built on the first closest_point() call (planning from geodesic paths,
  // whose faces are known, never needs it).
  void ensure_hierarchy() const;
  mutable std::once_flag built_;
  mutable std::vector<int> order_;
  mutable std::vector<Node> nodes_;
};

// Closest point on triangle (a, b, c) to p, with its barycentric coordinates.
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                          Eigen::Vector3d* barycentric);

}  // namespace robus::mesh
