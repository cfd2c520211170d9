#include "io/mesh_io.h"

#include <cmath>
#include <cstdint>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "core/whole_file.h"
#include "io/point_cloud.h"
#include "io/text_util.h"

namespace robus::io {
namespace {

std::vector<std::string> comment_lines(const std::vector<std::string>& comments) {
  std::vector<std::string> lines;
  for (const auto& c : comments) {
    // An empty comment is kept as an empty comment line (split_lines would drop it).
    if (c.empty()) lines.emplace_back();
    for (auto& l : text::split_lines(c)) lines.push_back(std::move(l));
  }
  return lines;
}

}  // namespace

std::vector<Eigen::Vector3d> vertex_normals(const std::vector<Eigen::Vector3d>& v,
                                            const std::vector<Eigen::Vector3i>& t, const Eigen::Vector3d& fallback) {
  std::vector<Eigen::Vector3d> n(v.size(), Eigen::Vector3d::Zero());
  for (const auto& f : t) {
    // The cross product's length is twice the area: the sum is area-weighted.
    const Eigen::Vector3d fn = (v[f[1]] - v[f[0]]).cross(v[f[2]] - v[f[0]]);
    for (int k = 0; k < 3; ++k) n[f[k]] += fn;
  }
  for (auto& x : n) x = x.norm() > 0 ? Eigen::Vector3d(x.normalized()) : fallback;
  return n;
}

void validate_mesh(const std::string& path, const TriangleMesh& m) {
  if (m.vertices.empty()) throw InputError(path, "empty mesh (no vertices)");
  if (m.triangles.empty()) throw InputError(path, "empty mesh (no faces)");
  if (!m.normals.empty() && m.normals.size() != m.vertices.size())
    throw InputError(path, std::to_string(m.normals.size()) + " normals for " + std::to_string(m.vertices.size()) + " vertices");
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    if (!m.vertices[i].allFinite())
      throw InputError(path, "vertex " + std::to_string(i) + " is not finite (NaN or inf coordinates)");
  for (std::size_t i = 0; i < m.normals.size(); ++i)
    if (!m.normals[i].allFinite()) throw InputError(path, "normal of vertex " + std::to_string(i) + " is not finite");
  const long long nv = static_cast<long long>(m.vertices.size());
  for (std::size_t i = 0; i < m.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (m.triangles[i][k] < 0 || m.triangles[i][k] >= nv)
        throw InputError(path, "triangle " + std::to_string(i) + " has vertex index " + std::to_string(m.triangles[i][k]) +
                                   " out of range [0, " + std::to_string(nv) + ")");
}

void write_mesh_ply(const std::string& path, const TriangleMesh& m, bool binary, bool force,
                    const std::vector<std::string>& comments) {
  validate_mesh(path, m);
  check_output_writable(path, force);
  if (path == "-") throw UsageError(path + ": meshes cannot be written to stdout");
  const bool nrm = !m.normals.empty();
  std::string s = std::string("ply\nformat ") + (binary ? "binary_little_endian" : "ascii") + " 1.0\n";
  for (const auto& l : comment_lines(comments)) s += "comment " + l + "\n";
  s += "element vertex " + std::to_string(m.vertices.size()) + "\n";
  s += "property float x\nproperty float y\nproperty float z\n";
  if (nrm) s += "property float nx\nproperty float ny\nproperty float nz\n";
  s += "element face " + std::to_string(m.triangles.size()) + "\n";
  s += "property list uchar int vertex_indices\nend_header\n";
  if (binary) {
    s.reserve(s.size() + m.vertices.size() * (nrm ? 24 : 12) + m.triangles.size() * 13);
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      for (int k = 0; k < 3; ++k) text::append_binary(s, static_cast<float>(m.vertices[i][k]));
      if (nrm)
        for (int k = 0; k < 3; ++k) text::append_binary(s, static_cast<float>(m.normals[i][k]));
    }
    for (const auto& t : m.triangles) {
      s += char(3);
      for (int k = 0; k < 3; ++k) text::append_binary(s, static_cast<std::int32_t>(t[k]));
    }
  } else {
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        if (k) s += ' ';
        text::append_number(s, static_cast<float>(m.vertices[i][k]));
      }
      if (nrm)
        for (int k = 0; k < 3; ++k) {
          s += ' ';
          text::append_number(s, static_cast<float>(m.normals[i][k]));
        }
      s += '\n';
    }
    for (const auto& t : m.triangles)
      s += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) + "\n";
  }
  write_text_output(path, s, force);
}

TriangleMesh read_mesh_ply(const std::string& path, std::vector<std::string>* comments) {
  const std::string bytes = read_whole_file(path);
  if (bytes.empty()) throw InputError(path, "empty file (not a PLY mesh)");
  if (!ply::looks_like_ply(bytes)) throw InputError(path, "not a PLY file (the first line is not 'ply')");
  const ply::File f = ply::parse(path, bytes);
  const ply::ElementData* v = f.find("vertex");
  if (!v) throw InputError(path, "PLY has no 'vertex' element");
  if (v->element.count == 0) throw InputError(path, "empty mesh (PLY element vertex 0)");
  const ply::ElementData* fe = f.find("face");
  if (!fe) throw InputError(path, "PLY has no 'face' element (a point cloud, not a mesh?)");
  if (fe->element.count == 0) throw InputError(path, "empty mesh (PLY element face 0)");

  auto scalar = [&](const char* nm) -> int {
    const int i = v->element.property_index(nm);
    if (i >= 0 && v->element.properties[static_cast<std::size_t>(i)].is_list)
      throw InputError(path, std::string("PLY vertex property '") + nm + "' is a list, expected a scalar");
    return i;
  };
  const int ix = scalar("x"), iy = scalar("y"), iz = scalar("z");
  if (ix < 0 || iy < 0 || iz < 0) throw InputError(path, "PLY vertex element lacks x, y and z");
  for (int i : {ix, iy, iz}) {
    const auto t = v->element.properties[static_cast<std::size_t>(i)].type;
    if (t != ply::Type::kFloat32 && t != ply::Type::kFloat64)
      throw InputError(path, std::string("PLY vertex coordinates must be float or double, not ") + ply::type_name(t));
  }
  const int inx = scalar("nx"), iny = scalar("ny"), inz = scalar("nz");
  const bool has_n = inx >= 0 || iny >= 0 || inz >= 0;
  if (has_n && (inx < 0 || iny < 0 || inz < 0))
    throw InputError(path, "PLY vertex element has some but not all of nx ny nz");

  int il = fe->element.property_index("vertex_indices");
  if (il < 0) il = fe->element.property_index("vertex_index");
  if (il < 0) throw InputError(path, "PLY face element has no vertex_indices (or vertex_index) list");
  const ply::Property& lp = fe->element.properties[static_cast<std::size_t>(il)];
  if (!lp.is_list) throw InputError(path, "PLY face property '" + lp.name + "' is not a list");
  if (lp.type == ply::Type::kFloat32 || lp.type == ply::Type::kFloat64)
    throw InputError(path, "PLY face indices must be integers, not " + std::string(ply::type_name(lp.type)));

  TriangleMesh m;
  const std::size_t n = v->element.count;
  const auto& vc = v->columns;
  auto val = [&](int p, std::size_t i) { return vc[static_cast<std::size_t>(p)].values[i]; };
  m.vertices.resize(n);
  for (std::size_t i = 0; i < n; ++i) m.vertices[i] = Eigen::Vector3d(val(ix, i), val(iy, i), val(iz, i));
  if (has_n) {
    m.normals.resize(n);
    for (std::size_t i = 0; i < n; ++i) m.normals[i] = Eigen::Vector3d(val(inx, i), val(iny, i), val(inz, i));
  }
  const ply::Column& fc = fe->columns[static_cast<std::size_t>(il)];
  m.triangles.reserve(fe->element.count);
  for (std::size_t r = 0; r < fe->element.count; ++r) {
    const std::size_t b = fc.offsets[r], k = fc.offsets[r + 1] - b;
    if (k < 3)
      throw InputError(path, "face " + std::to_string(r) + " has " + std::to_string(k) + " vertices (at least 3 needed)");
    if (k > 4)
      throw InputError(path, "face " + std::to_string(r) + " is a polygon with " + std::to_string(k) +
                                 " vertices (only triangles and quads are supported)");
    int idx[4];
    for (std::size_t j = 0; j < k; ++j) {
      const double x = fc.values[b + j];
      if (x < 0 || x >= static_cast<double>(n))
        throw InputError(path, "face " + std::to_string(r) + " has vertex index " + std::to_string(static_cast<long long>(x)) +
                                   " out of range [0, " + std::to_string(n) + ")");
      idx[j] = static_cast<int>(x);
    }
    m.triangles.emplace_back(idx[0], idx[1], idx[2]);
    if (k == 4) m.triangles.emplace_back(idx[0], idx[2], idx[3]);
  }
  if (comments) *comments = f.comments;
  validate_mesh(path, m);
  return m;
}

}  // namespace robus::io
