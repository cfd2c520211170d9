// Point-cloud files: PCD and PLY round trips, files written the way PCL and others write
// them, and strict rejection of malformed files (with a little fuzzing).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/errors.h"
#include "test_support.h"
#include "io/point_cloud.h"

namespace fs = std::filesystem;
using namespace robus;
using io::PointCloud;

namespace {

const fs::path& test_dir() { return test::scratch_dir("pointcloud"); }

std::string path_of(const std::string& name) { return (test_dir() / name).string(); }

std::string write_file(const std::string& name, const std::string& bytes) {
  return test::write_file(test_dir(), name, bytes);
}

std::string slurp(const std::string& p) { return test::read_file(p); }

PointCloud sample_cloud(std::size_t n, bool colors, bool normals, bool viewpoint) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.points.emplace_back(u(rng), u(rng) * 0.1f + 0.05f, u(rng));
    if (colors) c.colors.push_back({std::uint8_t(rng() & 0xff), std::uint8_t(rng() & 0xff), std::uint8_t(rng() & 0xff)});
    if (normals) c.normals.push_back(Eigen::Vector3f(u(rng), u(rng), 1.0f).normalized());
  }
  // Exercise the colour words PCL's float packing is most fragile with.
  if (colors && n >= 3) {
    c.colors[0] = {0, 0, 0};
    c.colors[1] = {255, 255, 255};
    c.colors[2] = {255, 0, 1};
  }
  if (viewpoint) {
    c.has_viewpoint = true;
    c.viewpoint_position = Eigen::Vector3d(0.0, 0.62, -0.3);
    c.viewpoint_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(2.1, Eigen::Vector3d(1, 0.2, -0.3).normalized()));
  }
  c.comment = "robus test cloud\nsecond line";
  return c;
}

std::string error_of(const std::string& path) {
  try {
    io::read_point_cloud(path);
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), path);
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << path << ": not an InputError: " << e.what();
    return "";
  }
  ADD_FAILURE() << path << ": read without error";
  return "";
}

// The reader must reject `bytes` with an InputError whose message names the file and contains
// `expect`.
void expect_rejected(const std::string& name, const std::string& bytes, const std::string& expect) {
  const auto p = write_file(name, bytes);
  const std::string msg = error_of(p);
  EXPECT_NE(msg.find(p), std::string::npos) << msg;
  EXPECT_NE(msg.find(expect), std::string::npos) << name << ": " << msg;
}

template <typename T>
std::string bin(T v) {
  std::string s(sizeof(T), '\0');
  std::memcpy(s.data(), &v, sizeof(T));
  return s;
}

const std::string kPcdHead =
    "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
    "COUNT 1 1 1\n";

}  // namespace

// ----- round trips ---------------------------------------------------------------------------

struct RoundTripCase {
  std::string ext;
  bool binary, colors, normals, viewpoint;
};

class PointCloudRoundTrip : public ::testing::TestWithParam<RoundTripCase> {};

TEST_P(PointCloudRoundTrip, PreservesEverything) {
  const auto& k = GetParam();
  const PointCloud c = sample_cloud(257, k.colors, k.normals, k.viewpoint);
  const std::string name = std::string("rt_") + (k.binary ? "bin" : "asc") + (k.colors ? "_rgb" : "") +
                           (k.normals ? "_n" : "") + (k.viewpoint ? "_vp" : "") + "." + k.ext;
  const auto p = path_of(name);
  io::write_point_cloud(p, c, k.binary, true);
  const PointCloud r = io::read_point_cloud(p);
  ASSERT_EQ(r.size(), c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    ASSERT_EQ(r.points[i], c.points[i]) << i;  // exact: float bits (binary) or shortest round-trip text
  }
  EXPECT_EQ(r.colors, c.colors);
  ASSERT_EQ(r.normals.size(), c.normals.size());
  for (std::size_t i = 0; i < c.normals.size(); ++i) ASSERT_EQ(r.normals[i], c.normals[i]) << i;
  // A PCD without a viewpoint states PCL's default, which reads back as the sensor at the origin.
  EXPECT_EQ(r.has_viewpoint, c.has_viewpoint || k.ext == std::string("pcd"));
  if (!c.has_viewpoint && r.has_viewpoint) {
    EXPECT_EQ(r.viewpoint_position, Eigen::Vector3d::Zero());
  }
  if (c.has_viewpoint) {
    EXPECT_LT((r.viewpoint_position - c.viewpoint_position).norm(), 1e-12);
    EXPECT_LT(r.viewpoint_orientation.angularDistance(c.viewpoint_orientation), 1e-9);
  }
  EXPECT_EQ(r.comment, c.comment);
  // Nothing but the output is left in the directory by the atomic writer.
  for (const auto& e : fs::directory_iterator(test_dir()))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

std::vector<RoundTripCase> round_trip_cases() {
  std::vector<RoundTripCase> v;
  for (const char* ext : {"pcd", "ply"})
    for (bool b : {true, false})
      for (int m = 0; m < 8; ++m) v.push_back({ext, b, (m & 1) != 0, (m & 2) != 0, (m & 4) != 0});
  return v;
}

INSTANTIATE_TEST_SUITE_P(PointCloudFormats, PointCloudRoundTrip, ::testing::ValuesIn(round_trip_cases()),
                         [](const ::testing::TestParamInfo<RoundTripCase>& i) {
                           const auto& k = i.param;
                           return k.ext + (k.binary ? "_binary" : "_ascii") + (k.colors ? "_rgb" : "") +
                                  (k.normals ? "_normals" : "") + (k.viewpoint ? "_viewpoint" : "");
                         });

TEST(PointCloudWrite, HeadersAreWhatPclAndOpen3dExpect) {
  const PointCloud c = sample_cloud(4, true, true, true);
  const auto pcd = path_of("hdr.pcd");
  io::write_pcd(pcd, c, true, true);
  const std::string s = slurp(pcd);
  EXPECT_EQ(s.rfind("# .PCD v0.7", 0), 0u);
  EXPECT_NE(s.find("\nFIELDS x y z rgb normal_x normal_y normal_z\n"), std::string::npos);
  EXPECT_NE(s.find("\nTYPE F F F F F F F\n"), std::string::npos);
  EXPECT_NE(s.find("\nWIDTH 4\nHEIGHT 1\nVIEWPOINT 0 0.62 -0.3 "), std::string::npos);
  EXPECT_NE(s.find("\nPOINTS 4\nDATA binary\n"), std::string::npos);
  // rgb is the 0x00RRGGBB word in a float: point 2 is (255, 0, 1).
  const std::size_t data = s.find("DATA binary\n") + 12;
  ASSERT_EQ(s.size() - data, 4u * 28u);
  std::uint32_t w;
  std::memcpy(&w, s.data() + data + 2 * 28 + 12, 4);
  EXPECT_EQ(w, 0x00ff0001u);
  // ascii PCD stores the colour word as an unsigned integer (TYPE U), as PCL does.
  io::write_pcd(pcd, c, false, true);
  const std::string a = slurp(pcd);
  EXPECT_NE(a.find("\nTYPE F F F U F F F\n"), std::string::npos);
  EXPECT_NE(a.find(" 16711681 "), std::string::npos);  // 0x00ff0001

  const auto ply = path_of("hdr.ply");
  io::write_ply(ply, c, true, true);
  const std::string b = slurp(ply);
  EXPECT_EQ(b.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_NE(b.find("\ncomment viewpoint 0 0.62 -0.3 "), std::string::npos);
  EXPECT_NE(b.find("element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                   "property float nx\nproperty float ny\nproperty float nz\n"
                   "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"),
            std::string::npos);
  EXPECT_EQ(b.size() - (b.find("end_header\n") + 11), 4u * 27u);
}

TEST(PointCloudWrite, RefusesBadCloudsAndExistingFiles) {
  const auto p = path_of("w.pcd");
  fs::remove(p);
  PointCloud empty;
  try {
    io::write_pcd(p, empty);
    FAIL() << "empty cloud written";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("empty point cloud"), std::string::npos);
    EXPECT_EQ(e.path(), p);
  }
  PointCloud c = sample_cloud(3, true, false, false);
  c.points[1].y() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(io::write_ply(path_of("w.ply"), c), InputError);
  c = sample_cloud(3, true, false, false);
  c.colors.pop_back();
  EXPECT_THROW(io::write_pcd(p, c), InputError);
  EXPECT_FALSE(fs::exists(p));
  c = sample_cloud(3, false, false, false);
  io::write_pcd(p, c);
  EXPECT_THROW(io::write_pcd(p, c), UsageError);  // exists, no force
  io::write_pcd(p, c, false, true);
  EXPECT_THROW(io::write_point_cloud(path_of("w.xyz"), c), UsageError);
}

// ----- files written by other software ------------------------------------------------------

TEST(PointCloudRead, PclStyleAsciiWithPaddingAndExtraFields) {
  // TYPE U rgb as PCL 1.13 writes ascii clouds, a padding field "_", a curvature and a
  // histogram field with COUNT 3, CRLF line ends, the default VIEWPOINT.
  const std::string text =
      "# .PCD v0.7 - Point Cloud Data file format\r\nVERSION 0.7\r\n"
      "FIELDS x y z _ rgb curvature hist\r\nSIZE 4 4 4 1 4 4 2\r\nTYPE F F F U U F I\r\n"
      "COUNT 1 1 1 1 1 1 3\r\nWIDTH 2\r\nHEIGHT 1\r\nVIEWPOINT 0 0 0 1 0 0 0\r\nPOINTS 2\r\nDATA ascii\r\n"
      "0.1 0.2 0.3 0 16711681 0.5 1 2 3\r\n-1e-3 2 3.5 0 4278190335 0 -4 5 6\r\n\r\n";
  const auto p = write_file("pcl_ascii.pcd", text);
  const PointCloud c = io::read_point_cloud(p);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.points[1], Eigen::Vector3f(-1e-3f, 2.0f, 3.5f));
  EXPECT_EQ(c.colors[0], (std::array<std::uint8_t, 3>{255, 0, 1}));
  EXPECT_EQ(c.colors[1], (std::array<std::uint8_t, 3>{0, 0, 255}));  // alpha byte ignored
  EXPECT_TRUE(c.has_viewpoint);  // PCL's default: the sensor at the origin
  EXPECT_EQ(c.viewpoint_position, Eigen::Vector3d::Zero());
  EXPECT_TRUE(c.normals.empty());
}

TEST(PointCloudRead, PclBinaryWithZeroPaddingAndDoubleFields) {
  // Fields x y z as double, rgb float, and the zero padding PCL leaves after binary data.
  std::string s =
      "VERSION .7\nFIELDS x y z rgb\nSIZE 8 8 8 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 1\nHEIGHT 2\n"
      "VIEWPOINT 1 2 3 0 0 0 1\nPOINTS 2\nDATA binary\n";
  const std::uint32_t w = 0x00102030;
  float fw;
  std::memcpy(&fw, &w, 4);
  for (int i = 0; i < 2; ++i) s += bin(0.25 * i) + bin(-0.5) + bin(1.5) + bin(fw);
  s += std::string(100, '\0');
  const PointCloud c = io::read_point_cloud(write_file("pcl_bin.pcd", s));
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.points[1], Eigen::Vector3f(0.25f, -0.5f, 1.5f));
  EXPECT_EQ(c.colors[1], (std::array<std::uint8_t, 3>{0x10, 0x20, 0x30}));
  ASSERT_TRUE(c.has_viewpoint);
  EXPECT_EQ(c.viewpoint_position, Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR(std::abs(c.viewpoint_orientation.z()), 1.0, 1e-15);
}

TEST(PointCloudRead, PlyFromOtherWriters) {
  // Double coordinates, extra properties, a face element and a camera element after the
  // vertices (as PCL writes), in big-endian order.
  auto be = [](auto v) {
    std::string s = bin(v);
    std::reverse(s.begin(), s.end());
    return s;
  };
  std::string s =
      "ply\nformat binary_big_endian 1.0\ncomment made by hand\nobj_info nothing\nelement vertex 2\n"
      "property double x\nproperty double y\nproperty double z\nproperty float quality\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
      "element face 1\nproperty list uchar int vertex_indices\nelement camera 1\nproperty float view_px\n"
      "end_header\n";
  for (int i = 0; i < 2; ++i) s += be(double(i)) + be(2.0) + be(-3.0) + be(0.5f) + "\x01\x02\x03\xff";
  s += std::string("\x03") + be(std::int32_t(0)) + be(std::int32_t(1)) + be(std::int32_t(1));
  s += be(7.0f);
  const PointCloud c = io::read_point_cloud(write_file("be.ply", s));
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.points[1], Eigen::Vector3f(1, 2, -3));
  EXPECT_EQ(c.colors[1], (std::array<std::uint8_t, 3>{1, 2, 3}));
  EXPECT_EQ(c.comment, "made by hand");

  const std::string a =
      "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\nproperty float y\r\n"
      "property float z\r\nproperty float nx\r\nproperty float ny\r\nproperty float nz\r\nend_header\r\n"
      "0 0 0 0 0 1\r\n\r\n1 2 3 0 1 0\r\n  -1.5e-2\t2 3 1 0 0  \r\n";
  const PointCloud d = io::read_point_cloud(write_file("ascii_crlf.ply", a));
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d.points[2], Eigen::Vector3f(-1.5e-2f, 2, 3));
  EXPECT_EQ(d.normals[1], Eigen::Vector3f(0, 1, 0));
  EXPECT_TRUE(d.colors.empty());
}

// ----- malformed files ----------------------------------------------------------------------

TEST(PointCloudRead, MissingEmptyAndUnknownFiles) {
  const auto missing = path_of("does_not_exist.pcd");
  EXPECT_NE(error_of(missing).find("cannot open"), std::string::npos);
  EXPECT_NE(error_of(test_dir().string()).find("directory"), std::string::npos);
  expect_rejected("empty.pcd", "", "empty file");
  expect_rejected("text.pcd", "hello world\n1 2 3\n", "unknown point-cloud format");
  expect_rejected("obj.ply", "v 1 2 3\nv 4 5 6\n", "unknown point-cloud format");
  expect_rejected("binary.ply", std::string("\x89PNG\r\n\x1a\n\0\0", 10), "unknown point-cloud format");
}

TEST(PointCloudRead, MalformedPcdHeaders) {
  const std::string tail = "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n";
  expect_rejected("no_data.pcd", kPcdHead + "WIDTH 1\nHEIGHT 1\nPOINTS 1\n", "before its DATA line");
  expect_rejected("keyword.pcd", kPcdHead + "COLOUR red\n" + tail, "unknown header keyword 'COLOUR'");
  expect_rejected("version.pcd", "VERSION 0.9\nFIELDS x y z\n", "unsupported PCD VERSION");
  expect_rejected("sizes.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\n" + tail, "SIZE has 2 entries");
  expect_rejected("types.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\n" + tail, "is not F, U or I");
  expect_rejected("fsize.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 2\nTYPE F F F\n" + tail, "TYPE F needs SIZE 4 or 8");
  expect_rejected("noxyz.pcd", "VERSION 0.7\nFIELDS x y q\nSIZE 4 4 4\nTYPE F F F\n" + tail, "lack x, y and z");
  expect_rejected("dup.pcd", "VERSION 0.7\nFIELDS x y z x\nSIZE 4 4 4 4\nTYPE F F F F\n" + tail, "appears twice");
  expect_rejected("dupline.pcd", kPcdHead + "WIDTH 1\nWIDTH 1\n" + tail, "duplicate WIDTH");
  expect_rejected("wh.pcd", kPcdHead + "WIDTH 2\nHEIGHT 2\nPOINTS 3\nDATA ascii\n1 2 3\n", "does not equal POINTS");
  expect_rejected("zero.pcd", kPcdHead + "WIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA ascii\n", "empty point cloud");
  expect_rejected("nowidth.pcd", kPcdHead + "POINTS 1\nDATA ascii\n1 2 3\n", "no WIDTH line");
  expect_rejected("neg.pcd", kPcdHead + "WIDTH -1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n", "non-negative integer");
  expect_rejected("huge.pcd", kPcdHead + "WIDTH 99999999999999999999999\n" + tail, "non-negative integer");
  expect_rejected("vp.pcd", kPcdHead + "VIEWPOINT 0 0 0 0 0 0 0\n" + tail, "quaternion is zero");
  expect_rejected("vp2.pcd", kPcdHead + "VIEWPOINT 0 0 nan 1 0 0 0\n" + tail, "bad VIEWPOINT");
  expect_rejected("compressed.pcd", kPcdHead + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary_compressed\n",
                  "binary_compressed data truncated");
  expect_rejected("datakind.pcd", kPcdHead + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA text\n", "unknown DATA format");
  expect_rejected("nul.pcd", kPcdHead + std::string("WIDTH 1\0\n", 9) + tail, "binary data");
  expect_rejected("rgbsize.pcd",
                  "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 2\nTYPE F F F U\n" + tail, "must be 4 bytes");
  expect_rejected("partnormal.pcd",
                  "VERSION 0.7\nFIELDS x y z normal_x\nSIZE 4 4 4 4\nTYPE F F F F\n" + tail, "not all of normal_x");
}

TEST(PointCloudRead, MalformedPcdData) {
  const std::string head = kPcdHead + "WIDTH 2\nHEIGHT 1\nPOINTS 2\n";
  expect_rejected("few_values.pcd", head + "DATA ascii\n1.0 2.0 3.0\n4.0 5.0\n", "line 12: expected 3 values, found 2");
  expect_rejected("many_values.pcd", head + "DATA ascii\n1 2 3\n4 5 6 7\n", "expected 3 values, found 4");
  expect_rejected("few_lines.pcd", head + "DATA ascii\n1.000 2.000 3.000\n", "found 1 of 2 points");
  expect_rejected("few_bytes.pcd", kPcdHead + "WIDTH 900\nPOINTS 900\nDATA ascii\n1 2 3\n", "cannot fit in 6 bytes");
  expect_rejected("many_lines.pcd", head + "DATA ascii\n1 2 3\n4 5 6\n7 8 9\n", "more data than POINTS");
  expect_rejected("word.pcd", head + "DATA ascii\n1 2 3\n4 five 6\n", "'five' is not a number");
  expect_rejected("nan.pcd", head + "DATA ascii\n1 2 3\n4 nan 6\n", "point 1 is not finite");
  expect_rejected("inf.pcd", head + "DATA ascii\n1 2 3\ninf 5 6\n", "point 1 is not finite");
  const std::string pts = bin(1.0f) + bin(2.0f) + bin(3.0f) + bin(4.0f) + bin(5.0f) + bin(6.0f);
  EXPECT_NO_THROW(io::read_point_cloud(write_file("bin_ok.pcd", head + "DATA binary\n" + pts)));
  expect_rejected("bin_short.pcd", head + "DATA binary\n" + pts.substr(0, 20), "truncated");
  expect_rejected("bin_long.pcd", head + "DATA binary\n" + pts + "junk", "size mismatch");
  expect_rejected("bin_nan.pcd",
                  head + "DATA binary\n" + pts.substr(0, 12) + bin(std::numeric_limits<float>::infinity()) +
                      pts.substr(16),
                  "point 1 is not finite");
  expect_rejected("normal_nan.pcd",
                  "VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\n"
                  "WIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3 nan 0 1\n",
                  "normal 0 is not finite");
}

TEST(PointCloudRead, MalformedPly) {
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n";
  expect_rejected("noend.ply", head, "no end_header");
  expect_rejected("format.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown PLY format");
  expect_rejected("noformat.ply", "ply\nelement vertex 1\nend_header\n", "element before the format line");
  expect_rejected("version.ply", "ply\nformat ascii 2.0\nend_header\n", "unsupported PLY version");
  expect_rejected("ptype.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty real x\nend_header\n1\n",
                  "unknown property type 'real'");
  expect_rejected("orphan.ply", "ply\nformat ascii 1.0\nproperty float x\nend_header\n", "property before any element");
  expect_rejected("keyword.ply", "ply\nformat ascii 1.0\nvertices 3\nend_header\n", "unknown header keyword");
  expect_rejected("count.ply", "ply\nformat ascii 1.0\nelement vertex many\nend_header\n", "element line must be");
  expect_rejected("novertex.ply", "ply\nformat ascii 1.0\nelement point 1\nproperty float x\nend_header\n1\n",
                  "no 'vertex' element");
  expect_rejected("empty.ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nend_header\n",
                  "empty point cloud");
  expect_rejected("noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
                  "lacks x, y and z");
  expect_rejected("few.ply", head + "end_header\n1.0 2.0 3.0\n4.0 5.0\n", "line 9 (element 'vertex' row 1): too few values");
  expect_rejected("extra.ply", head + "end_header\n1 2 3 4\n4 5 6\n", "more values than the properties");
  expect_rejected("rows.ply", head + "end_header\n1 2 3\n4 5 6\n7 8 9\n", "more rows than the header declares");
  expect_rejected("short.ply", head + "end_header\n1.0 2.0 3.0\n", "ends after 1 of 2 rows");
  expect_rejected("short2.ply", head + "end_header\n1 2 3\n", "has 2 rows but only 6 bytes remain");
  expect_rejected("nan.ply", head + "end_header\n1 2 3\n4 nan 6\n", "point 1 is not finite");
  expect_rejected("word.ply", head + "end_header\n1 2 3\n4 x 6\n", "'x' is not a number");
  expect_rejected("uchar.ply",
                  "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                  "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n1 2 3 256 0 0\n",
                  "is not a valid uchar");
  expect_rejected("viewpoint.ply",
                  "ply\nformat ascii 1.0\ncomment viewpoint 1 2 3\nelement vertex 1\nproperty float x\n"
                  "property float y\nproperty float z\nend_header\n1 2 3\n",
                  "malformed 'comment viewpoint' line");
  const std::string bhead = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                            "property float z\nend_header\n";
  const std::string pts = bin(1.0f) + bin(2.0f) + bin(3.0f) + bin(4.0f) + bin(5.0f) + bin(6.0f);
  EXPECT_NO_THROW(io::read_point_cloud(write_file("bin_ok.ply", bhead + pts)));
  expect_rejected("bin_short.ply", bhead + pts.substr(0, 17), "truncated");
  expect_rejected("bin_long.ply", bhead + pts + "x", "size mismatch");
  expect_rejected("bin_count.ply",
                  "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
                  "property float z\nend_header\n" + pts,
                  "truncated");
  expect_rejected("list.ply",
                  "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n" +
                      pts.substr(0, 12) + "\x03" + bin(std::int32_t(0)),
                  "truncated in element 'face'");
}

// Truncating a valid file anywhere, or corrupting bytes of its header or body, must give an
// InputError (or, for a harmless change, a valid cloud), never a crash or another exception.
TEST(PointCloudRead, FuzzTruncationAndByteFlips) {
  std::mt19937_64 rng(7);
  int rejected = 0, accepted = 0;
  for (const char* ext : {"pcd", "ply"}) {
    for (bool binary : {true, false}) {
      const PointCloud c = sample_cloud(40, true, true, true);
      const auto src = path_of(std::string("fuzz_src.") + ext);
      io::write_point_cloud(src, c, binary, true);
      const std::string good = slurp(src);
      const std::size_t header = good.find(ext == std::string("pcd") ? "DATA" : "end_header");
      ASSERT_NE(header, std::string::npos);
      const auto p = path_of(std::string("fuzz.") + ext);
      auto check = [&](const std::string& bytes, const std::string& what) {
        write_file(std::string("fuzz.") + ext, bytes);
        try {
          const PointCloud r = io::read_point_cloud(p);
          ASSERT_FALSE(r.points.empty()) << what;
          for (const auto& q : r.points) ASSERT_TRUE(q.allFinite()) << what;
          ++accepted;
        } catch (const InputError& e) {
          ASSERT_NE(std::string(e.what()).find(p), std::string::npos) << what;
          ++rejected;
        } catch (const std::exception& e) {
          FAIL() << what << ": unexpected exception " << e.what();
        }
      };
      for (int i = 0; i < 150; ++i) {
        const std::size_t cut = std::uniform_int_distribution<std::size_t>(0, good.size() - 1)(rng);
        check(good.substr(0, cut), std::string(ext) + " truncated at " + std::to_string(cut));
      }
      for (int i = 0; i < 300; ++i) {
        std::string bad = good;
        const bool in_header = i % 2 == 0;
        const std::size_t at = in_header ? std::uniform_int_distribution<std::size_t>(0, header + 10)(rng)
                                         : std::uniform_int_distribution<std::size_t>(0, good.size() - 1)(rng);
        const int flips = 1 + static_cast<int>(rng() % 3);
        for (int f = 0; f < flips; ++f) {
          const std::size_t k = std::min(bad.size() - 1, at + static_cast<std::size_t>(f));
          bad[k] = static_cast<char>(bad[k] ^ static_cast<char>(1 + rng() % 255));
        }
        check(bad, std::string(ext) + " bytes flipped at " + std::to_string(at));
      }
    }
  }
  EXPECT_GT(rejected, 600);
  EXPECT_GT(accepted, 0);
}
