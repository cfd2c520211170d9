// Triangle meshes as PLY: round trips, polygons from other writers, strict rejection.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/errors.h"
#include "test_support.h"
#include "core/provenance.h"
#include "io/mesh_io.h"
#include "sim/phantom.h"

namespace fs = std::filesystem;
using namespace robus;
using io::TriangleMesh;

namespace {

const fs::path& test_dir() { return test::scratch_dir("meshply"); }

std::string path_of(const std::string& name) { return (test_dir() / name).string(); }

std::string write_file(const std::string& name, const std::string& bytes) {
  return test::write_file(test_dir(), name, bytes);
}

std::string slurp(const std::string& p) { return test::read_file(p); }

template <typename T>
std::string bin(T v) {
  std::string s(sizeof(T), '\0');
  std::memcpy(s.data(), &v, sizeof(T));
  return s;
}

TriangleMesh skin(bool normals) {
  const sim::SkinMesh s = sim::Phantom().skin_mesh(24, 20);
  TriangleMesh m;
  m.vertices = s.vertices;
  if (normals) m.normals = s.normals;
  m.triangles = s.triangles;
  return m;
}

void expect_rejected(const std::string& name, const std::string& bytes, const std::string& expect) {
  const auto p = write_file(name, bytes);
  try {
    io::read_mesh_ply(p);
    ADD_FAILURE() << name << ": read without error";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(e.path(), p);
    EXPECT_NE(msg.find(p), std::string::npos) << msg;
    EXPECT_NE(msg.find(expect), std::string::npos) << name << ": " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << name << ": not an InputError: " << e.what();
  }
}

const std::string kAsciiHead =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n";
const std::string kQuadVerts = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n";

}  // namespace

class MeshPlyRoundTrip : public ::testing::TestWithParam<std::tuple<bool, bool>> {};

TEST_P(MeshPlyRoundTrip, PreservesGeometryAndComments) {
  const auto [binary, normals] = GetParam();
  const TriangleMesh m = skin(normals);
  const std::string prov = provenance().to_json().dump();
  const auto p = path_of(std::string("rt_") + (binary ? "bin" : "asc") + (normals ? "_n" : "") + ".ply");
  io::write_mesh_ply(p, m, binary, true, {"robus skin mesh\nframe phantom (RAS), m", "provenance " + prov});
  std::vector<std::string> comments;
  const TriangleMesh r = io::read_mesh_ply(p, &comments);
  ASSERT_EQ(r.vertices.size(), m.vertices.size());
  ASSERT_EQ(r.triangles.size(), m.triangles.size());
  ASSERT_EQ(r.normals.size(), m.normals.size());
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    // Stored as float32: exact to float precision.
    ASSERT_LT((r.vertices[i] - m.vertices[i]).norm(), 1e-7) << i;
    if (normals) {
      ASSERT_LT((r.normals[i] - m.normals[i]).norm(), 1e-6) << i;
    }
  }
  for (std::size_t i = 0; i < m.triangles.size(); ++i) ASSERT_EQ(r.triangles[i], m.triangles[i]) << i;
  ASSERT_EQ(comments.size(), 3u);
  EXPECT_EQ(comments[0], "robus skin mesh");
  EXPECT_EQ(comments[1], "frame phantom (RAS), m");
  EXPECT_EQ(comments[2], "provenance " + prov);
  const std::string bytes = slurp(p);
  EXPECT_NE(bytes.find("element face " + std::to_string(m.triangles.size()) +
                       "\nproperty list uchar int vertex_indices\nend_header\n"),
            std::string::npos);
  if (binary) {
    const std::size_t data = bytes.find("end_header\n") + 11;
    EXPECT_EQ(bytes.size() - data, m.vertices.size() * (normals ? 24u : 12u) + m.triangles.size() * 13u);
  }
}

INSTANTIATE_TEST_SUITE_P(MeshPlyVariants, MeshPlyRoundTrip,
                         ::testing::Combine(::testing::Bool(), ::testing::Bool()),
                         [](const ::testing::TestParamInfo<std::tuple<bool, bool>>& i) {
                           return std::string(std::get<0>(i.param) ? "binary" : "ascii") +
                                  (std::get<1>(i.param) ? "_normals" : "");
                         });

TEST(MeshPly, QuadsAreSplitAndOtherWritersAreRead) {
  // vertex_index with uint items and a ushort count, a quad and a triangle, CRLF.
  const std::string a =
      "ply\r\nformat ascii 1.0\r\ncomment from elsewhere\r\nelement vertex 4\r\nproperty double x\r\n"
      "property double y\r\nproperty double z\r\nproperty uchar red\r\nelement face 2\r\n"
      "property list ushort uint vertex_index\r\nend_header\r\n"
      "0 0 0 1\r\n1 0 0 2\r\n1 1 0 3\r\n0 1 0 4\r\n4 0 1 2 3\r\n3 3 2 1\r\n";
  std::vector<std::string> comments;
  const TriangleMesh m = io::read_mesh_ply(write_file("quad.ply", a), &comments);
  ASSERT_EQ(m.vertices.size(), 4u);
  ASSERT_EQ(m.triangles.size(), 3u);
  EXPECT_EQ(m.triangles[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(m.triangles[1], Eigen::Vector3i(0, 2, 3));
  EXPECT_EQ(m.triangles[2], Eigen::Vector3i(3, 2, 1));
  EXPECT_EQ(comments, std::vector<std::string>{"from elsewhere"});
  EXPECT_TRUE(m.normals.empty());

  // Binary with double vertices, normals and an extra per-face property.
  std::string b =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
      "property double z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 1\n"
      "property uchar flags\nproperty list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 3; ++i) b += bin(0.1 * i) + bin(0.2) + bin(1e-9) + bin(0.0f) + bin(0.0f) + bin(1.0f);
  b += std::string("\x07\x03", 2) + bin(std::int32_t(2)) + bin(std::int32_t(1)) + bin(std::int32_t(0));
  const TriangleMesh d = io::read_mesh_ply(write_file("double.ply", b));
  ASSERT_EQ(d.triangles.size(), 1u);
  EXPECT_EQ(d.vertices[2], Eigen::Vector3d(0.2, 0.2, 1e-9));  // doubles kept exactly
  EXPECT_EQ(d.triangles[0], Eigen::Vector3i(2, 1, 0));
  EXPECT_EQ(d.normals[1], Eigen::Vector3d(0, 0, 1));
}

TEST(MeshPly, MalformedFilesAreInputErrors) {
  const std::string face1 = "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  expect_rejected("empty.ply", "", "empty file");
  expect_rejected("notply.ply", "solid ascii\nfacet normal 0 0 1\n", "not a PLY file");
  expect_rejected("noend.ply", kAsciiHead + "element face 1\n", "no end_header");
  expect_rejected("pentagon.ply",
                  "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n" +
                      face1 + kQuadVerts + "2 2 0\n5 0 1 2 3 4\n",
                  "polygon with 5 vertices (only triangles and quads are supported)");
  expect_rejected("segment.ply", kAsciiHead + face1 + kQuadVerts + "2 0 1\n", "face 0 has 2 vertices");
  expect_rejected("range.ply", kAsciiHead + face1 + kQuadVerts + "3 0 1 4\n", "vertex index 4 out of range [0, 4)");
  expect_rejected("negative.ply", kAsciiHead + face1 + kQuadVerts + "3 0 -1 2\n", "vertex index -1 out of range");
  expect_rejected("nan.ply", kAsciiHead + face1 + "0 0 0\n1 nan 0\n1 1 0\n0 1 0\n3 0 1 2\n",
                  "vertex 1 is not finite");
  expect_rejected("inf.ply", kAsciiHead + face1 + "0 0 0\n1 0 0\n1 1 -inf\n0 1 0\n3 0 1 2\n", "vertex 2 is not finite");
  expect_rejected("nofaces.ply",
                  kAsciiHead + "element face 0\nproperty list uchar int vertex_indices\nend_header\n" + kQuadVerts,
                  "empty mesh (PLY element face 0)");
  expect_rejected("cloud.ply", kAsciiHead + "end_header\n" + kQuadVerts, "no 'face' element");
  expect_rejected("novertices.ply",
                  "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\n" +
                      face1 + "3 0 1 2\n",
                  "empty mesh (PLY element vertex 0)");
  expect_rejected("intxyz.ply",
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty int x\nproperty int y\nproperty int z\n" + face1 +
                      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                  "must be float or double");
  expect_rejected("floatidx.ply",
                  kAsciiHead + "element face 1\nproperty list uchar float vertex_indices\nend_header\n" + kQuadVerts +
                      "3 0 1 2\n",
                  "indices must be integers");
  expect_rejected("noindices.ply",
                  kAsciiHead + "element face 1\nproperty list uchar int corners\nend_header\n" + kQuadVerts + "3 0 1 2\n",
                  "no vertex_indices");
  expect_rejected("partial_normals.ply",
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "property float nx\n" + face1 + "0 0 0 1\n1 0 0 1\n0 1 0 1\n3 0 1 2\n",
                  "not all of nx ny nz");
  expect_rejected("fewfaces.ply", kAsciiHead + "element face 2\nproperty list uchar int vertex_indices\nend_header\n" +
                                      kQuadVerts + "3 0 1 2\n",
                  "ends after 1 of 2 rows");
  const std::string bhead =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n" + face1;
  std::string verts;
  for (int i = 0; i < 9; ++i) verts += bin(float(i % 2));
  const std::string tri = std::string("\x03") + bin(std::int32_t(0)) + bin(std::int32_t(1)) + bin(std::int32_t(2));
  EXPECT_NO_THROW(io::read_mesh_ply(write_file("bin_ok.ply", bhead + verts + tri)));
  expect_rejected("bin_trunc.ply", bhead + verts + tri.substr(0, 9), "truncated in element 'face'");
  expect_rejected("bin_long.ply", bhead + verts + tri + tri, "size mismatch");
  expect_rejected("bin_bigcount.ply", bhead + verts + "\xff" + tri.substr(1), "truncated in element 'face'");
}

TEST(MeshPly, WriterValidatesAndIsAtomic) {
  TriangleMesh m = skin(false);
  const auto p = path_of("w.ply");
  fs::remove(p);
  m.triangles[5][1] = static_cast<int>(m.vertices.size());
  try {
    io::write_mesh_ply(p, m);
    FAIL() << "bad index written";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), p);
    EXPECT_NE(std::string(e.what()).find("triangle 5 has vertex index"), std::string::npos) << e.what();
  }
  m = skin(false);
  m.vertices[3].x() = std::nan("");
  EXPECT_THROW(io::write_mesh_ply(p, m), InputError);
  m = skin(true);
  m.normals.pop_back();
  EXPECT_THROW(io::write_mesh_ply(p, m), InputError);
  EXPECT_THROW(io::write_mesh_ply(p, TriangleMesh{}), InputError);
  EXPECT_FALSE(fs::exists(p));
  io::write_mesh_ply(p, skin(false));
  EXPECT_THROW(io::write_mesh_ply(p, skin(false)), UsageError);  // exists, no force
  EXPECT_NO_THROW(io::write_mesh_ply(p, skin(true), false, true));
  for (const auto& e : fs::directory_iterator(test_dir()))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

TEST(MeshPly, FuzzTruncationAndByteFlips) {
  std::mt19937_64 rng(11);
  int rejected = 0;
  for (bool binary : {true, false}) {
    const auto src = path_of("fuzz_src.ply");
    io::write_mesh_ply(src, skin(true), binary, true, {"fuzz"});
    const std::string good = slurp(src);
    const std::size_t header = good.find("end_header");
    const auto p = path_of("fuzz.ply");
    auto check = [&](const std::string& bytes, const std::string& what) {
      write_file("fuzz.ply", bytes);
      try {
        const TriangleMesh r = io::read_mesh_ply(p);
        for (const auto& t : r.triangles)
          for (int k = 0; k < 3; ++k) ASSERT_TRUE(t[k] >= 0 && t[k] < static_cast<int>(r.vertices.size())) << what;
      } catch (const InputError& e) {
        ASSERT_NE(std::string(e.what()).find(p), std::string::npos) << what;
        ++rejected;
      } catch (const std::exception& e) {
        FAIL() << what << ": unexpected exception " << e.what();
      }
    };
    for (int i = 0; i < 150; ++i) {
      const std::size_t cut = std::uniform_int_distribution<std::size_t>(0, good.size() - 1)(rng);
      check(good.substr(0, cut), "truncated at " + std::to_string(cut));
    }
    for (int i = 0; i < 300; ++i) {
      std::string bad = good;
      const std::size_t at = i % 2 == 0 ? std::uniform_int_distribution<std::size_t>(0, header + 10)(rng)
                                        : std::uniform_int_distribution<std::size_t>(0, good.size() - 1)(rng);
      bad[at] = static_cast<char>(bad[at] ^ static_cast<char>(1 + rng() % 255));
      check(bad, "byte flipped at " + std::to_string(at));
    }
  }
  EXPECT_GT(rejected, 300);
}
