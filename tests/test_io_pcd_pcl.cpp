// PCD files written by PCL itself (pcl::PCDWriter: ascii, binary, binary_compressed; organized
// clouds with NaN points; rgb and rgba; extra fields; PCL's default and non-default viewpoints),
// hand-written old VERSION .5 headers, and malformed files: robus reads what PCL reads, with the
// same points and colours as PCL's own reading of the file, and refuses the rest with an
// InputError naming the file (never a crash, a hang or an allocation the file cannot back).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "core/errors.h"
#include "io/point_cloud.h"
#include "test_support.h"

using namespace robus;
using io::PointCloud;

namespace {

std::string path_of(const std::string& name) { return (test::scratch_dir("pcd_pcl") / name).string(); }
std::string write_file(const std::string& name, const std::string& bytes) {
  return test::write_file(test::scratch_dir("pcd_pcl"), name, bytes);
}

enum class Enc { kAscii, kBinary, kCompressed };
const Enc kEncodings[] = {Enc::kAscii, Enc::kBinary, Enc::kCompressed};
const char* enc_name(Enc e) { return e == Enc::kAscii ? "ascii" : e == Enc::kBinary ? "binary" : "binary_compressed"; }

template <typename PointT>
std::string save(const std::string& name, const pcl::PointCloud<PointT>& c, Enc e) {
  const std::string p = path_of(name + "_" + enc_name(e) + ".pcd");
  pcl::PCDWriter w;
  const int rc = e == Enc::kAscii ? w.writeASCII(p, c) : e == Enc::kBinary ? w.writeBinary(p, c) : w.writeBinaryCompressed(p, c);
  EXPECT_EQ(rc, 0) << p;
  return p;
}

template <typename PointT>
pcl::PointCloud<PointT> pcl_read(const std::string& p) {
  pcl::PointCloud<PointT> c;
  EXPECT_EQ(pcl::io::loadPCDFile<PointT>(p, c), 0) << p;
  return c;
}

template <typename PointT>
bool valid(const PointT& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
}

// robus's reading against PCL's: the valid points in order, bit-exact coordinates, the colours.
template <typename PointT>
void expect_same_as_pcl(const std::string& p, bool colours) {
  SCOPED_TRACE(p);
  const auto ref = pcl_read<PointT>(p);
  const PointCloud c = io::read_point_cloud(p);
  std::size_t k = 0;
  for (const auto& q : ref) {
    if (!valid(q)) continue;
    ASSERT_LT(k, c.size());
    ASSERT_EQ(c.points[k], Eigen::Vector3f(q.x, q.y, q.z)) << "point " << k;
    if constexpr (std::is_same_v<PointT, pcl::PointXYZRGB> || std::is_same_v<PointT, pcl::PointXYZRGBA>) {
      if (colours) {
        ASSERT_EQ(c.colors[k], (std::array<std::uint8_t, 3>{q.r, q.g, q.b})) << "point " << k;
      }
    }
    ++k;
  }
  EXPECT_EQ(k, c.size());
  EXPECT_EQ(c.has_colors(), colours);
}

pcl::PointCloud<pcl::PointXYZRGB> random_rgb(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  pcl::PointCloud<pcl::PointXYZRGB> c;
  for (std::size_t i = 0; i < n; ++i) {
    pcl::PointXYZRGB p;
    p.x = u(rng);
    p.y = u(rng);
    p.z = 0.5f + u(rng);
    p.r = static_cast<std::uint8_t>(rng());
    p.g = static_cast<std::uint8_t>(rng());
    p.b = static_cast<std::uint8_t>(rng());
    c.push_back(p);
  }
  return c;
}

// An organized (HEIGHT > 1) RGBA cloud as a stereo camera gives it: NaN where there is no depth.
pcl::PointCloud<pcl::PointXYZRGBA> organized_rgba(unsigned w, unsigned h) {
  pcl::PointCloud<pcl::PointXYZRGBA> c(w, h);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (unsigned v = 0; v < h; ++v)
    for (unsigned u = 0; u < w; ++u) {
      auto& p = c.at(u, v);
      if ((u * 7 + v * 3) % 11 == 0 || v == 0) {
        p.x = p.y = p.z = nan;
      } else {
        p.z = 0.6f + 0.001f * float(u + v);
        p.x = (float(u) - w / 2.0f) * p.z / 500.0f;
        p.y = (float(v) - h / 2.0f) * p.z / 500.0f;
      }
      p.r = static_cast<std::uint8_t>(u * 5);
      p.g = static_cast<std::uint8_t>(v * 9);
      p.b = static_cast<std::uint8_t>(u ^ v);
      p.a = static_cast<std::uint8_t>(200 + u % 50);
    }
  c.is_dense = false;
  return c;
}

void expect_rejected(const std::string& name, const std::string& bytes, const std::string& expect) {
  const auto p = write_file(name, bytes);
  try {
    io::read_point_cloud(p);
    ADD_FAILURE() << name << " was accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(p), std::string::npos) << m;
    EXPECT_NE(m.find(expect), std::string::npos) << name << ": " << m;
  }
}

}  // namespace

TEST(PcdFromPcl, RgbInEveryEncoding) {
  const auto c = random_rgb(777, 1);
  for (Enc e : kEncodings) expect_same_as_pcl<pcl::PointXYZRGB>(save("rgb", c, e), true);
}

TEST(PcdFromPcl, OrganizedRgbaWithNaNPoints) {
  const auto c = organized_rgba(64, 48);
  std::size_t valid_points = 0;
  for (const auto& p : c) valid_points += valid(p);
  for (Enc e : kEncodings) {
    const auto p = save("organized_rgba", c, e);
    expect_same_as_pcl<pcl::PointXYZRGBA>(p, true);
    EXPECT_EQ(io::read_point_cloud(p).size(), valid_points);
    EXPECT_LT(valid_points, c.size());
  }
}

TEST(PcdFromPcl, ExtraFieldsNormalsIntensityLabels) {
  pcl::PointCloud<pcl::PointXYZRGBNormal> n;
  pcl::PointCloud<pcl::PointXYZI> in;
  pcl::PointCloud<pcl::PointXYZL> lab;
  const auto base = random_rgb(300, 2);
  for (std::size_t i = 0; i < base.size(); ++i) {
    pcl::PointXYZRGBNormal p;
    p.x = base[i].x, p.y = base[i].y, p.z = base[i].z;
    p.rgb = base[i].rgb;
    const Eigen::Vector3f nv = Eigen::Vector3f(base[i].x, base[i].y, 1.0f).normalized();
    p.normal_x = nv.x(), p.normal_y = nv.y(), p.normal_z = nv.z();
    p.curvature = 0.01f * float(i);
    n.push_back(p);
    pcl::PointXYZI q;
    q.x = p.x, q.y = p.y, q.z = p.z, q.intensity = float(i);
    in.push_back(q);
    pcl::PointXYZL l;
    l.x = p.x, l.y = p.y, l.z = p.z, l.label = static_cast<std::uint32_t>(i % 5);
    lab.push_back(l);
  }
  for (Enc e : kEncodings) {
    const auto pn = save("normals", n, e);
    const auto ref = pcl_read<pcl::PointXYZRGBNormal>(pn);
    const PointCloud c = io::read_point_cloud(pn);
    ASSERT_EQ(c.size(), ref.size()) << pn;
    ASSERT_TRUE(c.has_normals());
    ASSERT_TRUE(c.has_colors());
    for (std::size_t i = 0; i < c.size(); ++i) {
      ASSERT_EQ(c.points[i], ref[i].getVector3fMap()) << pn << " " << i;
      ASSERT_EQ(c.normals[i], ref[i].getNormalVector3fMap()) << pn << " " << i;
      ASSERT_EQ(c.colors[i], (std::array<std::uint8_t, 3>{ref[i].r, ref[i].g, ref[i].b})) << pn << " " << i;
    }
    expect_same_as_pcl<pcl::PointXYZ>(save("intensity", in, e), false);
    expect_same_as_pcl<pcl::PointXYZ>(save("label", lab, e), false);
  }
}

TEST(PcdFromPcl, ViewpointsDefaultMeansSensorAtOrigin) {
  auto c = random_rgb(50, 3);
  for (Enc e : kEncodings) {
    const PointCloud d = io::read_point_cloud(save("default_vp", c, e));
    EXPECT_TRUE(d.has_viewpoint);
    EXPECT_EQ(d.viewpoint_position, Eigen::Vector3d::Zero());
    EXPECT_EQ(d.viewpoint_orientation.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  }
  c.sensor_origin_ = Eigen::Vector4f(0.1f, 0.62f, -0.3f, 0.0f);
  c.sensor_orientation_ = Eigen::Quaternionf(Eigen::AngleAxisf(2.1f, Eigen::Vector3f(1, 0.2f, -0.3f).normalized()));
  for (Enc e : kEncodings) {
    const PointCloud d = io::read_point_cloud(save("vp", c, e));
    ASSERT_TRUE(d.has_viewpoint);
    EXPECT_LT((d.viewpoint_position - c.sensor_origin_.head<3>().cast<double>()).norm(), 1e-6);
    EXPECT_LT(d.viewpoint_orientation.angularDistance(c.sensor_orientation_.cast<double>()), 1e-5);
  }
}

TEST(PcdFromPcl, OldVersionHeaders) {
  // VERSION .5 (COLUMNS, no VIEWPOINT, no COUNT) and .6 headers as old PCL and ROS tools wrote them.
  const std::string v5 =
      "# .PCD v.5 - Point Cloud Data file format\nVERSION .5\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\n"
      "WIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n0.1 0.2 0.3 4.2108e+06\n1 2 3 4.2108e+06\n-1 -2 -3 4.2108e+06\n";
  const std::string v5cols =
      "VERSION .5\nCOLUMNS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n";
  const std::string v6 =
      "# .PCD v.6 - Point Cloud Data file format\nVERSION .6\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
      "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n";
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"v5.pcd", v5}, {"v5cols.pcd", v5cols}, {"v6.pcd", v6}}) {
    const auto p = write_file(name, text);
    pcl::PointCloud<pcl::PointXYZ> ref;
    const bool pcl_reads = pcl::io::loadPCDFile<pcl::PointXYZ>(p, ref) == 0;
    const PointCloud c = io::read_point_cloud(p);
    EXPECT_TRUE(c.has_viewpoint) << name;  // none: the sensor at the origin
    if (pcl_reads) {
      ASSERT_EQ(c.size(), ref.size()) << name;
      for (std::size_t i = 0; i < c.size(); ++i) EXPECT_EQ(c.points[i], ref[i].getVector3fMap()) << name;
    }
  }
  const PointCloud c5 = io::read_point_cloud(path_of("v5.pcd"));
  ASSERT_EQ(c5.size(), 3u);
  EXPECT_EQ(c5.points[2], Eigen::Vector3f(-1, -2, -3));
}

TEST(PcdFromPcl, RobusWritesWhatPclReads) {
  PointCloud c;
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 400; ++i) {
    c.points.emplace_back(u(rng), u(rng), u(rng));
    c.colors.push_back({std::uint8_t(rng()), std::uint8_t(rng()), std::uint8_t(rng())});
  }
  c.has_viewpoint = true;
  c.viewpoint_position = Eigen::Vector3d(0.0, 0.62, -0.3);
  c.comment = "made by a test";
  for (auto data : {io::PcdData::kAscii, io::PcdData::kBinary, io::PcdData::kBinaryCompressed}) {
    const auto p = path_of("robus_" + std::to_string(int(data)) + ".pcd");
    io::write_pcd(p, c, data, true);
    const auto ref = pcl_read<pcl::PointXYZRGB>(p);
    ASSERT_EQ(ref.size(), c.size()) << p;
    for (std::size_t i = 0; i < c.size(); ++i) {
      ASSERT_EQ(ref[i].getVector3fMap(), c.points[i]) << p;
      ASSERT_EQ((std::array<std::uint8_t, 3>{ref[i].r, ref[i].g, ref[i].b}), c.colors[i]) << p;
    }
    EXPECT_NEAR(ref.sensor_origin_.y(), 0.62f, 1e-7);
    const PointCloud r = io::read_point_cloud(p);
    EXPECT_EQ(r.points, c.points);
    EXPECT_EQ(r.colors, c.colors);
    EXPECT_EQ(r.comment, c.comment);
    EXPECT_EQ(r.viewpoint_position, c.viewpoint_position);
  }
}

TEST(PcdFromPcl, MalformedFilesAreRefusedNamingTheFile) {
  const auto c = random_rgb(200, 5);
  const std::string good = test::read_file(save("good", c, Enc::kCompressed));
  const std::size_t data = good.find("DATA binary_compressed\n");
  ASSERT_NE(data, std::string::npos);
  const std::size_t body = data + std::strlen("DATA binary_compressed\n");
  std::uint32_t cs, us;
  std::memcpy(&cs, good.data() + body, 4);
  std::memcpy(&us, good.data() + body + 4, 4);
  ASSERT_EQ(us, 200u * 16u);
  auto with_words = [&](std::uint32_t a, std::uint32_t b) {
    std::string s = good;
    std::memcpy(&s[body], &a, 4);
    std::memcpy(&s[body + 4], &b, 4);
    return s;
  };
  expect_rejected("c_trunc.pcd", good.substr(0, body + 8 + cs / 2), "truncated or corrupt");
  expect_rejected("c_nowords.pcd", good.substr(0, body + 5), "no compressed-size words");
  expect_rejected("c_len.pcd", with_words(cs + 1000, us), "truncated or corrupt");
  expect_rejected("c_zero.pcd", with_words(0, us), "truncated or corrupt");
  expect_rejected("c_usize.pcd", with_words(cs, us + 16), "size mismatch");
  {
    std::string s = good;  // sizes sound, LZF stream garbage
    for (std::size_t k = body + 8; k < body + 8 + cs; ++k) s[k] = static_cast<char>(0xe0 | (k & 0x1f));
    expect_rejected("c_garbage.pcd", s, "PCL could not decode");
  }
  {
    // A huge WIDTH: the header would need far more bytes than the compressed block can hold.
    std::string s = good;
    const std::size_t w = s.find("WIDTH 200\n"), pts = s.find("POINTS 200\n");
    ASSERT_NE(w, std::string::npos);
    s.replace(pts, 11, "POINTS 200000000\n");
    s.replace(w, 10, "WIDTH 200000000\n");
    expect_rejected("c_huge.pcd", s, "size mismatch");
    std::string t = s;
    const std::size_t b2 = t.find("DATA binary_compressed\n") + std::strlen("DATA binary_compressed\n");
    const std::uint32_t big = 3200000000u;  // = 200000000 points x 16 bytes
    std::memcpy(&t[b2 + 4], &big, 4);
    expect_rejected("c_ratio.pcd", t, "cannot hold");
  }
  const std::string bin = test::read_file(save("good", c, Enc::kBinary));
  {
    std::string s = bin;
    s.replace(s.find("WIDTH 200\n"), 10, "WIDTH 4000000000\n");
    s.replace(s.find("POINTS 200\n"), 11, "POINTS 4000000000\n");
    expect_rejected("b_huge.pcd", s, "truncated");
  }
  expect_rejected("b_trunc.pcd", bin.substr(0, bin.size() - 7), "truncated");
  const std::string asc = test::read_file(save("good", c, Enc::kAscii));
  expect_rejected("a_trunc.pcd", asc.substr(0, asc.rfind('\n', asc.size() * 2 / 3) + 1), "ascii data truncated");
  expect_rejected("a_cut.pcd", asc.substr(0, asc.rfind('\n', asc.size() - 2) + 4), "expected 4 values");
  {
    std::string s = asc;
    s.replace(s.find("SIZE 4 4 4 4"), 12, "SIZE 4 4 4 8");
    expect_rejected("a_size.pcd", s, "must be 4 bytes");
  }
  expect_rejected("all_nan.pcd",
                  "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n"
                  "nan nan nan\nnan nan nan\n",
                  "all 2 points are NaN");
}

TEST(PcdFromPcl, FuzzCompressedAndOrganizedFiles) {
  std::mt19937_64 rng(11);
  int rejected = 0, accepted = 0;
  const std::string good = test::read_file(save("fuzz_src", organized_rgba(20, 10), Enc::kCompressed));
  const std::size_t header = good.find("DATA");
  const auto p = path_of("fuzz.pcd");
  auto check = [&](const std::string& bytes, const std::string& what) {
    write_file("fuzz.pcd", bytes);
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
  check(good, "the good file");
  for (int i = 0; i < 200; ++i) {
    const std::size_t cut = std::uniform_int_distribution<std::size_t>(0, good.size() - 1)(rng);
    check(good.substr(0, cut), "truncated at " + std::to_string(cut));
  }
  for (int i = 0; i < 400; ++i) {
    std::string bad = good;
    const std::size_t at = i % 2 == 0 ? std::uniform_int_distribution<std::size_t>(0, header + 30)(rng)
                                      : std::uniform_int_distribution<std::size_t>(0, good.size() - 1)(rng);
    for (int f = 0, flips = 1 + static_cast<int>(rng() % 3); f < flips; ++f) {
      const std::size_t k = std::min(bad.size() - 1, at + static_cast<std::size_t>(f));
      bad[k] = static_cast<char>(bad[k] ^ static_cast<char>(1 + rng() % 255));
    }
    check(bad, "bytes flipped at " + std::to_string(at));
  }
  EXPECT_GT(rejected, 200);
  EXPECT_GT(accepted, 1);
}
