// Point clouds, the format-independent part: validation, reading and writing by format, and the
// viewpoint helpers both formats use. The formats are in point_cloud_pcd.cpp and
// point_cloud_ply.cpp.
#include "io/point_cloud.h"

#include <cmath>
#include <string>
#include <vector>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "core/whole_file.h"
#include "io/point_cloud_detail.h"
#include "io/text_util.h"

namespace robus::io {
namespace detail {

std::string viewpoint_numbers(const PointCloud& c) {
  std::string s;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  if (c.has_viewpoint) {
    t = c.viewpoint_position;
    q = c.viewpoint_orientation.normalized();
  }
  const double v[7] = {t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z()};
  for (int i = 0; i < 7; ++i) {
    if (i) s += ' ';
    text::append_number(s, v[i]);
  }
  return s;
}

bool parse_viewpoint(const std::vector<std::string>& tok, std::size_t first, Eigen::Vector3d& t,
                     Eigen::Quaterniond& q, std::string& why) {
  if (tok.size() != first + 7) {
    why = "expected 7 numbers (tx ty tz qw qx qy qz), found " + std::to_string(tok.size() - first);
    return false;
  }
  double v[7];
  for (int i = 0; i < 7; ++i) {
    if (!text::parse_double(tok[first + i], v[i]) || !std::isfinite(v[i])) {
      why = text::quote(tok[first + i]) + " is not a finite number";
      return false;
    }
  }
  t = Eigen::Vector3d(v[0], v[1], v[2]);
  q = Eigen::Quaterniond(v[3], v[4], v[5], v[6]);
  if (q.norm() < 1e-9) {
    why = "orientation quaternion is zero";
    return false;
  }
  q.normalize();
  return true;
}

bool is_default_viewpoint(const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
  return t.isZero(0.0) && q.w() == 1.0 && q.x() == 0.0 && q.y() == 0.0 && q.z() == 0.0;
}

void write_cloud_bytes(const std::string& path, const std::string& bytes, bool force) {
  if (path == "-") throw UsageError(path + ": point clouds and meshes cannot be written to stdout");
  write_text_output(path, bytes, force);
}

}  // namespace detail

std::string read_file_bytes(const std::string& path) { return read_whole_file(path); }

void validate_point_cloud(const std::string& path, const PointCloud& c) {
  if (c.points.empty()) throw InputError(path, "empty point cloud (no points)");
  if (!c.colors.empty() && c.colors.size() != c.points.size())
    throw InputError(path, std::to_string(c.colors.size()) + " colours for " + std::to_string(c.points.size()) + " points");
  if (!c.normals.empty() && c.normals.size() != c.points.size())
    throw InputError(path, std::to_string(c.normals.size()) + " normals for " + std::to_string(c.points.size()) + " points");
  for (std::size_t i = 0; i < c.points.size(); ++i)
    if (!c.points[i].allFinite())
      throw InputError(path, "point " + std::to_string(i) + " is not finite (NaN or inf coordinates)");
  for (std::size_t i = 0; i < c.normals.size(); ++i)
    if (!c.normals[i].allFinite())
      throw InputError(path, "normal " + std::to_string(i) + " is not finite (NaN or inf)");
  if (c.has_viewpoint &&
      (!c.viewpoint_position.allFinite() || !c.viewpoint_orientation.coeffs().allFinite() ||
       c.viewpoint_orientation.norm() < 1e-9))
    throw InputError(path, "viewpoint is not finite or its quaternion is zero");
}

void write_point_cloud(const std::string& path, const PointCloud& cloud, bool binary, bool force) {
  const std::string ext = file_extension(path);
  if (ext == "pcd") return write_pcd(path, cloud, binary, force);
  if (ext == "ply") return write_ply(path, cloud, binary, force);
  throw UsageError(path + ": unknown point-cloud extension (use .pcd or .ply)");
}

PointCloud read_point_cloud(const std::string& path) {
  const std::string bytes = read_whole_file(path);
  if (bytes.empty()) throw InputError(path, "empty file (not a PCD or PLY point cloud)");
  if (ply::looks_like_ply(bytes)) return detail::read_ply_cloud(path, bytes);
  // PCD: a '#' banner or a header keyword first.
  const std::size_t b = bytes.find_first_not_of(" \t\r\n");
  if (b != std::string::npos &&
      (bytes[b] == '#' || bytes.compare(b, 7, "VERSION") == 0 || bytes.compare(b, 6, "FIELDS") == 0))
    return detail::read_pcd(path, bytes);
  throw InputError(path, "unknown point-cloud format (expected a PCD or PLY file)");
}

}  // namespace robus::io
