// PCD v0.7 (PCL's format): the reader and the writer. Self-contained so that reading PCD can move
// to PCL without touching the PLY part: besides the text helpers (io/text_util.h) it uses only the
// shared core (validate_point_cloud, and the viewpoint and output helpers of point_cloud_detail.h).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "io/point_cloud.h"
#include "io/point_cloud_detail.h"
#include "io/text_util.h"

namespace robus::io {
namespace {

float rgb_to_float(const std::array<std::uint8_t, 3>& c) {
  const std::uint32_t w = (std::uint32_t(c[0]) << 16) | (std::uint32_t(c[1]) << 8) | std::uint32_t(c[2]);
  float f;
  std::memcpy(&f, &w, 4);
  return f;
}

std::array<std::uint8_t, 3> word_to_rgb(std::uint32_t w) {
  return {std::uint8_t((w >> 16) & 0xff), std::uint8_t((w >> 8) & 0xff), std::uint8_t(w & 0xff)};
}

struct PcdField {
  std::string name;
  int size = 4;
  char type = 'F';
  std::uint64_t count = 1;
  std::size_t offset = 0;  // bytes from the start of a binary point record
  std::size_t first = 0;   // index of its first value in an ascii line
};

double read_scalar(const char* p, int size, char type) {
  switch (type) {
    case 'F':
      if (size == 4) { float f; std::memcpy(&f, p, 4); return f; }
      { double d; std::memcpy(&d, p, 8); return d; }
    case 'U':
      switch (size) {
        case 1: { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
        case 2: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
        case 4: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
        default: { std::uint64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
      }
    default:
      switch (size) {
        case 1: { std::int8_t v; std::memcpy(&v, p, 1); return v; }
        case 2: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
        case 4: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
        default: { std::int64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
      }
  }
}

}  // namespace

namespace detail {

PointCloud read_pcd(const std::string& path, const std::string& bytes) {
  auto fail = [&](const std::string& why) -> void { throw InputError(path, why); };
  std::vector<PcdField> fields;
  bool have[10] = {};  // VERSION FIELDS SIZE TYPE COUNT WIDTH HEIGHT VIEWPOINT POINTS DATA
  std::vector<std::string> sizes, types, counts;
  std::uint64_t width = 0, height = 1, points = 0;
  Eigen::Vector3d vp_t = Eigen::Vector3d::Zero();
  Eigen::Quaterniond vp_q = Eigen::Quaterniond::Identity();
  std::string data_kind;
  PointCloud cloud;
  std::vector<std::string> comments;

  std::size_t pos = 0;
  int line_no = 0;
  const char* const keys[] = {"VERSION", "FIELDS", "SIZE", "TYPE", "COUNT",
                              "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  while (data_kind.empty()) {
    const std::size_t e = bytes.find('\n', pos);
    if (e == std::string::npos) fail("PCD header ends before its DATA line (truncated header)");
    std::string line = bytes.substr(pos, e - pos);
    pos = e + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = "PCD header line " + std::to_string(line_no) + ": ";
    if (!text::printable(line)) fail(where + "contains binary data (corrupt header)");
    std::size_t b = line.find_first_not_of(" \t");
    if (b == std::string::npos) continue;
    if (line[b] == '#') {
      if (line.compare(b, 6, "# .PCD") == 0) continue;  // the standard banner
      std::string c = line.substr(b + 1);
      if (!c.empty() && c[0] == ' ') c.erase(0, 1);
      comments.push_back(c);
      continue;
    }
    const auto tok = text::split_ws(line);
    std::string key = tok[0];
    if (key == "COLUMNS") key = "FIELDS";  // PCD 0.5 spelling
    int k = -1;
    for (int i = 0; i < 10; ++i)
      if (key == keys[i]) k = i;
    if (k < 0) fail(where + "unknown header keyword " + text::quote(tok[0]));
    if (have[k]) fail(where + "duplicate " + key + " line");
    have[k] = true;
    const std::size_t nv = tok.size() - 1;
    auto one_u64 = [&](std::uint64_t& v) {
      if (nv != 1 || !text::parse_u64(tok[1], v)) fail(where + key + " must be one non-negative integer");
    };
    switch (k) {
      case 0:
        if (nv != 1 || (tok[1] != "0.7" && tok[1] != ".7" && tok[1] != "0.6" && tok[1] != ".6"))
          fail(where + "unsupported PCD VERSION " + text::quote(nv ? tok[1] : "") + " (expected 0.7)");
        break;
      case 1:
        if (nv == 0) fail(where + "FIELDS lists no fields");
        for (std::size_t i = 1; i < tok.size(); ++i) fields.push_back({tok[i]});
        break;
      case 2: sizes.assign(tok.begin() + 1, tok.end()); break;
      case 3: types.assign(tok.begin() + 1, tok.end()); break;
      case 4: counts.assign(tok.begin() + 1, tok.end()); break;
      case 5: one_u64(width); break;
      case 6: one_u64(height); break;
      case 7: {
        std::string why;
        if (!parse_viewpoint(tok, 1, vp_t, vp_q, why)) fail(where + "bad VIEWPOINT: " + why);
        break;
      }
      case 8: one_u64(points); break;
      case 9:
        if (nv != 1) fail(where + "DATA must be ascii, binary or binary_compressed");
        data_kind = tok[1];
        if (data_kind == "binary_compressed")
          fail("PCD DATA binary_compressed is not supported (convert it first, e.g. "
               "pcl_convert_pcd_ascii_binary IN OUT 1)");
        if (data_kind != "ascii" && data_kind != "binary")
          fail(where + "unknown DATA format " + text::quote(data_kind) + " (expected ascii or binary)");
        break;
    }
  }
  if (!have[1]) fail("PCD header has no FIELDS line");
  if (!have[2]) fail("PCD header has no SIZE line");
  if (!have[3]) fail("PCD header has no TYPE line");
  if (!have[5]) fail("PCD header has no WIDTH line");
  const std::size_t nf = fields.size();
  if (sizes.size() != nf) fail("PCD SIZE has " + std::to_string(sizes.size()) + " entries for " + std::to_string(nf) + " FIELDS");
  if (types.size() != nf) fail("PCD TYPE has " + std::to_string(types.size()) + " entries for " + std::to_string(nf) + " FIELDS");
  if (have[4] && counts.size() != nf)
    fail("PCD COUNT has " + std::to_string(counts.size()) + " entries for " + std::to_string(nf) + " FIELDS");
  std::size_t stride = 0, values_per_point = 0;
  int ix = -1, iy = -1, iz = -1, irgb = -1, inx = -1, iny = -1, inz = -1;
  for (std::size_t i = 0; i < nf; ++i) {
    PcdField& f = fields[i];
    std::uint64_t s = 0;
    if (!text::parse_u64(sizes[i], s) || (s != 1 && s != 2 && s != 4 && s != 8))
      fail("PCD field " + text::quote(f.name) + ": SIZE " + text::quote(sizes[i]) + " is not 1, 2, 4 or 8");
    f.size = static_cast<int>(s);
    if (types[i].size() != 1 || (types[i][0] != 'F' && types[i][0] != 'U' && types[i][0] != 'I'))
      fail("PCD field " + text::quote(f.name) + ": TYPE " + text::quote(types[i]) + " is not F, U or I");
    f.type = types[i][0];
    if (f.type == 'F' && f.size != 4 && f.size != 8)
      fail("PCD field " + text::quote(f.name) + ": TYPE F needs SIZE 4 or 8");
    if (have[4] && (!text::parse_u64(counts[i], f.count) || f.count == 0 || f.count > (1u << 20)))
      fail("PCD field " + text::quote(f.name) + ": COUNT " + text::quote(counts[i]) + " is not a positive integer");
    f.offset = stride;
    f.first = values_per_point;
    stride += static_cast<std::size_t>(f.size) * f.count;
    values_per_point += f.count;
    auto claim = [&](int& slot) {
      if (slot >= 0) fail("PCD field " + text::quote(f.name) + " appears twice");
      slot = static_cast<int>(i);
    };
    if (f.name == "x") claim(ix);
    else if (f.name == "y") claim(iy);
    else if (f.name == "z") claim(iz);
    else if (f.name == "rgb" || f.name == "rgba") claim(irgb);
    else if (f.name == "normal_x") claim(inx);
    else if (f.name == "normal_y") claim(iny);
    else if (f.name == "normal_z") claim(inz);
  }
  if (values_per_point > (1u << 16) || stride > (1u << 20))
    fail("PCD point record of " + std::to_string(values_per_point) + " values (" + std::to_string(stride) +
         " bytes) is unreasonably large");
  if (ix < 0 || iy < 0 || iz < 0) fail("PCD FIELDS lack x, y and z");
  for (int i : {ix, iy, iz, inx, iny, inz}) {
    if (i < 0) continue;
    if (fields[i].type != 'F' || fields[i].count != 1)
      fail("PCD field " + text::quote(fields[i].name) + " must be a single float (TYPE F, COUNT 1)");
  }
  const bool has_normals = inx >= 0 || iny >= 0 || inz >= 0;
  if (has_normals && (inx < 0 || iny < 0 || inz < 0))
    fail("PCD FIELDS have some but not all of normal_x normal_y normal_z");
  if (irgb >= 0 && (fields[irgb].size != 4 || fields[irgb].count != 1 || fields[irgb].type == 'I'))
    fail("PCD field " + text::quote(fields[irgb].name) + " must be 4 bytes (TYPE F or U, COUNT 1)");
  if (!have[8]) points = width * height;
  if (height == 0 || width == 0 || points == 0) fail("empty point cloud (PCD POINTS 0)");
  if (width > std::numeric_limits<std::uint64_t>::max() / height || width * height != points)
    fail("PCD WIDTH x HEIGHT (" + std::to_string(width) + " x " + std::to_string(height) +
         ") does not equal POINTS " + std::to_string(points));

  const std::size_t remaining = bytes.size() - pos;
  const std::size_t n = static_cast<std::size_t>(points);
  if (data_kind == "binary") {
    const std::size_t expected = n * stride;
    if (stride != 0 && n > remaining / stride)
      fail("PCD binary data truncated: " + std::to_string(points) + " points of " + std::to_string(stride) +
           " bytes need " + std::to_string(static_cast<double>(points) * stride) + " bytes, the file has " +
           std::to_string(remaining));
    // PCL pads binary files with zero bytes after the data; anything else is a size mismatch.
    for (std::size_t k = pos + expected; k < bytes.size(); ++k)
      if (bytes[k] != '\0')
        fail("PCD binary data size mismatch: expected " + std::to_string(expected) + " bytes for " +
             std::to_string(points) + " points, found " + std::to_string(remaining));
  } else if (n > (remaining + 1) / (2 * values_per_point)) {
    fail("PCD ascii data truncated: " + std::to_string(points) + " points cannot fit in " +
         std::to_string(remaining) + " bytes");
  }

  cloud.points.resize(n);
  if (irgb >= 0) cloud.colors.resize(n);
  if (has_normals) cloud.normals.resize(n);

  if (data_kind == "binary") {
    const char* base = bytes.data() + pos;
    for (std::size_t i = 0; i < n; ++i) {
      const char* rec = base + i * stride;
      auto get = [&](int f) {
        return static_cast<float>(read_scalar(rec + fields[f].offset, fields[f].size, fields[f].type));
      };
      cloud.points[i] = Eigen::Vector3f(get(ix), get(iy), get(iz));
      if (has_normals) cloud.normals[i] = Eigen::Vector3f(get(inx), get(iny), get(inz));
      if (irgb >= 0) {
        std::uint32_t w;
        std::memcpy(&w, rec + fields[irgb].offset, 4);
        cloud.colors[i] = word_to_rgb(w);
      }
    }
  } else {
    // One point per line, values separated by spaces.
    const char* p = bytes.data() + pos;
    const char* end = bytes.data() + bytes.size();
    std::vector<const char*> tb(values_per_point), te(values_per_point);
    std::size_t i = 0;
    int data_line = line_no;
    while (p < end) {
      const char* le = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
      if (!le) le = end;
      ++data_line;
      // Tokenise [p, le).
      std::size_t nt = 0;
      const char* q = p;
      bool blank = true;
      while (q < le) {
        while (q < le && (*q == ' ' || *q == '\t' || *q == '\r')) ++q;
        if (q >= le) break;
        blank = false;
        const char* b = q;
        while (q < le && *q != ' ' && *q != '\t' && *q != '\r') ++q;
        if (nt < values_per_point) { tb[nt] = b; te[nt] = q; }
        ++nt;
      }
      p = le + (le < end ? 1 : 0);
      if (blank) continue;
      auto where = [&]() { return "PCD line " + std::to_string(data_line) + ": "; };
      if (i >= n) fail(where() + "more data than POINTS " + std::to_string(points) + " (size mismatch)");
      if (nt != values_per_point)
        fail(where() + "expected " + std::to_string(values_per_point) + " values, found " + std::to_string(nt));
      auto num = [&](int f) {
        double v;
        const std::size_t t = fields[f].first;
        if (!text::parse_double(tb[t], te[t], v))
          fail(where() + text::quote(std::string(tb[t], te[t])) + " is not a number (field " + fields[f].name + ")");
        return static_cast<float>(v);
      };
      cloud.points[i] = Eigen::Vector3f(num(ix), num(iy), num(iz));
      if (has_normals) cloud.normals[i] = Eigen::Vector3f(num(inx), num(iny), num(inz));
      if (irgb >= 0) {
        const std::size_t t = fields[irgb].first;
        const std::string s(tb[t], te[t]);
        std::uint64_t w = 0;
        double d = 0.0;
        if (text::parse_u64(s, w) && w <= 0xffffffffULL) {
          // PCL writes the packed word as an unsigned integer.
        } else if (fields[irgb].type == 'F' && text::parse_double(s, d)) {
          const float f = static_cast<float>(d);
          std::uint32_t u;
          std::memcpy(&u, &f, 4);
          w = u;
        } else {
          fail(where() + text::quote(s) + " is not a packed colour (field " + fields[irgb].name + ")");
        }
        cloud.colors[i] = word_to_rgb(static_cast<std::uint32_t>(w));
      }
      ++i;
    }
    if (i < n)
      fail("PCD ascii data truncated: found " + std::to_string(i) + " of " + std::to_string(points) + " points");
  }
  cloud.comment = text::join_lines(comments);
  if (have[7] && !is_default_viewpoint(vp_t, vp_q)) {
    cloud.has_viewpoint = true;
    cloud.viewpoint_position = vp_t;
    cloud.viewpoint_orientation = vp_q;
  }
  validate_point_cloud(path, cloud);
  return cloud;
}

}  // namespace detail

void write_pcd(const std::string& path, const PointCloud& cloud, bool binary, bool force) {
  validate_point_cloud(path, cloud);
  check_output_writable(path, force);
  const bool rgb = cloud.has_colors(), nrm = cloud.has_normals();
  const std::size_t n = cloud.size();
  const int nf = 3 + (rgb ? 1 : 0) + (nrm ? 3 : 0);
  auto repeat = [&](const char* v) {
    std::string s;
    for (int i = 0; i < nf; ++i) s += std::string(" ") + v;
    return s;
  };
  std::string out = "# .PCD v0.7 - Point Cloud Data file format\n";
  for (const auto& line : text::split_lines(cloud.comment)) out += line.empty() ? "#\n" : "# " + line + "\n";
  out += "VERSION 0.7\nFIELDS x y z";
  if (rgb) out += " rgb";
  if (nrm) out += " normal_x normal_y normal_z";
  // The packed colour is a float in binary files (as PCL's PointXYZRGB) and an unsigned
  // integer in ascii files (as PCL writes it: the float bit patterns are denormals).
  std::string type_line = "\nTYPE F F F";
  if (rgb) type_line += binary ? " F" : " U";
  if (nrm) type_line += " F F F";
  out += "\nSIZE" + repeat("4") + type_line + "\nCOUNT" + repeat("1") + "\n";
  out += "WIDTH " + std::to_string(n) + "\nHEIGHT 1\nVIEWPOINT " + detail::viewpoint_numbers(cloud) + "\n";
  out += "POINTS " + std::to_string(n) + "\nDATA " + (binary ? "binary" : "ascii") + "\n";
  if (binary) {
    out.reserve(out.size() + n * 4 * static_cast<std::size_t>(nf));
    for (std::size_t i = 0; i < n; ++i) {
      const auto& p = cloud.points[i];
      text::append_binary(out, p.x());
      text::append_binary(out, p.y());
      text::append_binary(out, p.z());
      if (rgb) text::append_binary(out, rgb_to_float(cloud.colors[i]));
      if (nrm) {
        text::append_binary(out, cloud.normals[i].x());
        text::append_binary(out, cloud.normals[i].y());
        text::append_binary(out, cloud.normals[i].z());
      }
    }
  } else {
    out.reserve(out.size() + n * 12 * static_cast<std::size_t>(nf));
    for (std::size_t i = 0; i < n; ++i) {
      const auto& p = cloud.points[i];
      for (int k = 0; k < 3; ++k) {
        if (k) out += ' ';
        text::append_number(out, p[k]);
      }
      if (rgb) {
        const auto& c = cloud.colors[i];
        out += ' ';
        out += std::to_string((std::uint32_t(c[0]) << 16) | (std::uint32_t(c[1]) << 8) | std::uint32_t(c[2]));
      }
      if (nrm)
        for (int k = 0; k < 3; ++k) {
          out += ' ';
          text::append_number(out, cloud.normals[i][k]);
        }
      out += '\n';
    }
  }
  detail::write_cloud_bytes(path, out, force);
}

}  // namespace robus::io
