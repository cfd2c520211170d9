#pragma once
// Internal to the point-cloud files (point_cloud.cpp, point_cloud_pcd.cpp, point_cloud_ply.cpp):
// what the format parts share and what the common core (read_point_cloud, write_point_cloud)
// calls. Not for other callers: the public interface is io/point_cloud.h.
#include <string>
#include <vector>

#include "io/point_cloud.h"

namespace robus::io::detail {

// The viewpoint as the seven numbers "tx ty tz qw qx qy qz" (shortest exact decimals); the
// identity at the origin when the cloud has none, and the orientation normalised.
std::string viewpoint_numbers(const PointCloud& cloud);

// Parses the seven viewpoint numbers from tok[first ...]. On success sets t and q (normalised)
// and returns true; otherwise returns false with the reason in `why` (wrong count, a token that is
// not a finite number, a zero quaternion), leaving the message's file and line to the caller.
bool parse_viewpoint(const std::vector<std::string>& tok, std::size_t first, Eigen::Vector3d& t, Eigen::Quaterniond& q,
                     std::string& why);

// True for the identity at the origin, which PCD files state when there is no viewpoint.
bool is_default_viewpoint(const Eigen::Vector3d& t, const Eigen::Quaterniond& q);

// Writes a whole encoded cloud atomically; UsageError for "-" (a cloud is not a stream of text).
void write_cloud_bytes(const std::string& path, const std::string& bytes, bool force);

// The format readers, on a file already in memory (`path` for the messages). Both validate the
// cloud (validate_point_cloud) and throw InputError(path, ...) on any problem.
PointCloud read_pcd(const std::string& path, const std::string& bytes);        // point_cloud_pcd.cpp
PointCloud read_ply_cloud(const std::string& path, const std::string& bytes);  // point_cloud_ply.cpp

}  // namespace robus::io::detail
