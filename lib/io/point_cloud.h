#pragma once
// Point clouds on disk: PCD v0.7 (PCL) and PLY, read and written by robus.
//
// The layout robus writes is documented in schemas/pointcloud.md: coordinates in metres in the
// frame the producer states (normally the phantom's RAS frame), colour as 8-bit RGB, optional
// unit normals, and the sensor viewpoint (position and orientation of the camera's optical
// frame: x right, y down, z forward, expressed in the cloud's frame).
//
// Readers are strict: every problem (unknown format, bad or truncated header, a body that does
// not match the header, non-finite coordinates, an empty cloud) is an InputError naming the
// file. Writers are atomic (core/atomic_output.h) and refuse to overwrite without `force`.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace robus::io {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;                 // m
  std::vector<std::array<std::uint8_t, 3>> colors;    // r, g, b; empty or one per point
  std::vector<Eigen::Vector3f> normals;                // unit normals; empty or one per point
  // Sensor origin and orientation (camera optical frame -> cloud frame) when known.
  Eigen::Vector3d viewpoint_position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond viewpoint_orientation = Eigen::Quaterniond::Identity();
  bool has_viewpoint = false;
  // Free text (may span lines): PCD '#' header lines, PLY 'comment' lines.
  std::string comment;

  std::size_t size() const { return points.size(); }
  bool has_colors() const { return !colors.empty(); }
  bool has_normals() const { return !normals.empty(); }
};

// PCD v0.7, written through PCL: FIELDS x y z [rgb] [normal_x normal_y normal_z], all float32 (rgb
// is the 0x00RRGGBB word stored in a float, as PCL does; an unsigned integer in ascii files),
// WIDTH = POINTS, HEIGHT 1, VIEWPOINT tx ty tz qw qx qy qz (identity at the origin when the cloud
// has no viewpoint), DATA binary, ascii or binary_compressed (PCL's LZF).
enum class PcdData { kAscii, kBinary, kBinaryCompressed };
void write_pcd(const std::string& path, const PointCloud& cloud, PcdData data, bool force = false);
void write_pcd(const std::string& path, const PointCloud& cloud, bool binary = true, bool force = false);

// PLY 1.0, binary_little_endian or ascii: element vertex with x y z float, [nx ny nz float],
// [red green blue uchar]; the viewpoint as a header line
// "comment viewpoint tx ty tz qw qx qy qz".
void write_ply(const std::string& path, const PointCloud& cloud, bool binary = true, bool force = false);

// Writes PCD or PLY by the extension of `path` (".pcd", ".ply"); anything else is a UsageError.
void write_point_cloud(const std::string& path, const PointCloud& cloud, bool binary = true,
                       bool force = false);

// Reads a PCD (through PCL: ascii, binary or binary_compressed, VERSION .5 to 0.7, organized or
// not) or PLY (ascii, binary_little_endian, binary_big_endian) point cloud, recognised by its
// content. PCD fields other than x y z, rgb/rgba and normal_x/y/z are skipped, as are PLY vertex
// properties other than x y z, nx ny nz and red green blue, and PLY elements other than vertex.
// PCD points whose x, y and z are all NaN (no depth) are dropped. A PCD whose VIEWPOINT is PCL's
// default (0 0 0 1 0 0 0), or that has none, has the sensor at the cloud's origin (has_viewpoint
// true, and a log line says so).
PointCloud read_point_cloud(const std::string& path);

// Validation used by the writers and the reader: throws InputError(path, problem) when the
// cloud is empty, a point or normal is not finite, or colours/normals do not match the points.
void validate_point_cloud(const std::string& path, const PointCloud& cloud);

// ---------------------------------------------------------------------------------------------
// A general PLY reader shared by the point-cloud and mesh readers (io/mesh_io.h).
namespace ply {

enum class Type : std::uint8_t { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };
enum class Format : std::uint8_t { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct Property {
  std::string name;
  Type type = Type::kFloat32;   // the value type (the item type of a list)
  bool is_list = false;
  Type count_type = Type::kUInt8;
};

struct Element {
  std::string name;
  std::size_t count = 0;
  std::vector<Property> properties;
  int property_index(const std::string& name) const;  // -1 when absent
};

// One property's values for every row of its element. Scalars: values.size() == count.
// Lists: the rows' items concatenated, row r being values[offsets[r] .. offsets[r + 1]).
struct Column {
  std::vector<double> values;
  std::vector<std::size_t> offsets;  // empty for scalars, count + 1 entries for lists
};

struct ElementData {
  Element element;
  std::vector<Column> columns;  // one per property, in header order
};

struct File {
  Format format = Format::kAscii;
  std::vector<std::string> comments;   // 'comment' lines without the keyword
  std::vector<ElementData> elements;   // in file order
  const ElementData* find(const std::string& name) const;
};

// True when `bytes` start like a PLY file ("ply" and a line break).
bool looks_like_ply(const std::string& bytes);
// Parses a whole PLY file already read into memory; every problem is InputError(path, ...).
File parse(const std::string& path, const std::string& bytes);
const char* type_name(Type t);
std::size_t type_size(Type t);

}  // namespace ply

// Reads a whole file into memory (InputError when it cannot be opened or is a directory). The same
// as read_whole_file (core/whole_file.h), which new code should call.
std::string read_file_bytes(const std::string& path);

}  // namespace robus::io
