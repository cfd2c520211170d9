#include "io/point_cloud.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/atomic_output.h"
#include "core/errors.h"

namespace robus::io {
namespace {

static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE float sizes expected");
#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "robus point-cloud I/O assumes a little-endian host"
#endif

// ----- small text helpers -------------------------------------------------------------------

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    const std::size_t b = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t') ++i;
    if (i > b) out.push_back(s.substr(b, i - b));
  }
  return out;
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> out;
  if (s.empty()) return out;
  std::size_t b = 0;
  for (;;) {
    const std::size_t e = s.find('\n', b);
    std::string line = s.substr(b, e == std::string::npos ? std::string::npos : e - b);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    out.push_back(line);
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return out;
}

// A printable header line: no control characters other than tab.
bool printable(const std::string& line) {
  for (unsigned char c : line)
    if ((c < 0x20 && c != '\t') || c == 0x7f) return false;
  return true;
}

std::string quote_text(const std::string& s, std::size_t max = 60) {
  std::string t = s.size() > max ? s.substr(0, max) + "..." : s;
  return "'" + t + "'";
}

bool parse_u64(const std::string& s, std::uint64_t& v) {
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_double(const char* b, const char* e, double& v) {
  if (b < e && *b == '+') ++b;
  if (b == e) return false;
  const auto r = std::from_chars(b, e, v);
  if (r.ec == std::errc::result_out_of_range) {
    // Subnormal or huge: fall back to strtod semantics via a bounded copy.
    std::string tmp(b, e);
    char* end = nullptr;
    v = std::strtod(tmp.c_str(), &end);
    return end == tmp.c_str() + tmp.size();
  }
  return r.ec == std::errc() && r.ptr == e;
}

bool parse_double(const std::string& s, double& v) { return parse_double(s.data(), s.data() + s.size(), v); }

void append_number(std::string& out, double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, r.ptr);
}

void append_number(std::string& out, float v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, r.ptr);
}

template <typename T>
void append_binary(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

float rgb_to_float(const std::array<std::uint8_t, 3>& c) {
  const std::uint32_t w = (std::uint32_t(c[0]) << 16) | (std::uint32_t(c[1]) << 8) | std::uint32_t(c[2]);
  float f;
  std::memcpy(&f, &w, 4);
  return f;
}

std::array<std::uint8_t, 3> word_to_rgb(std::uint32_t w) {
  return {std::uint8_t((w >> 16) & 0xff), std::uint8_t((w >> 8) & 0xff), std::uint8_t(w & 0xff)};
}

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
    append_number(s, v[i]);
  }
  return s;
}

// Parses "tx ty tz qw qx qy qz" tokens starting at `first`.
bool parse_viewpoint(const std::vector<std::string>& tok, std::size_t first, Eigen::Vector3d& t,
                     Eigen::Quaterniond& q, std::string& why) {
  if (tok.size() != first + 7) {
    why = "expected 7 numbers (tx ty tz qw qx qy qz), found " + std::to_string(tok.size() - first);
    return false;
  }
  double v[7];
  for (int i = 0; i < 7; ++i) {
    if (!parse_double(tok[first + i], v[i]) || !std::isfinite(v[i])) {
      why = quote_text(tok[first + i]) + " is not a finite number";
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

void write_bytes_atomic(const std::string& path, const std::string& bytes, bool force) {
  AtomicOutput out(path, force);
  if (out.is_stdout()) throw UsageError(path + ": point clouds and meshes cannot be written to stdout");
  {
    std::ofstream f(out.temp_path(), std::ios::binary);
    if (!f) throw RuntimeFailure(path + ": cannot open for writing");
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.flush();
    if (!f) throw RuntimeFailure(path + ": write failed");
  }
  out.commit();
}

// ----- PCD ----------------------------------------------------------------------------------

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
    if (!printable(line)) fail(where + "contains binary data (corrupt header)");
    std::size_t b = line.find_first_not_of(" \t");
    if (b == std::string::npos) continue;
    if (line[b] == '#') {
      if (line.compare(b, 6, "# .PCD") == 0) continue;  // the standard banner
      std::string c = line.substr(b + 1);
      if (!c.empty() && c[0] == ' ') c.erase(0, 1);
      comments.push_back(c);
      continue;
    }
    const auto tok = split_ws(line);
    std::string key = tok[0];
    if (key == "COLUMNS") key = "FIELDS";  // PCD 0.5 spelling
    int k = -1;
    for (int i = 0; i < 10; ++i)
      if (key == keys[i]) k = i;
    if (k < 0) fail(where + "unknown header keyword " + quote_text(tok[0]));
    if (have[k]) fail(where + "duplicate " + key + " line");
    have[k] = true;
    const std::size_t nv = tok.size() - 1;
    auto one_u64 = [&](std::uint64_t& v) {
      if (nv != 1 || !parse_u64(tok[1], v)) fail(where + key + " must be one non-negative integer");
    };
    switch (k) {
      case 0:
        if (nv != 1 || (tok[1] != "0.7" && tok[1] != ".7" && tok[1] != "0.6" && tok[1] != ".6"))
          fail(where + "unsupported PCD VERSION " + quote_text(nv ? tok[1] : "") + " (expected 0.7)");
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
          fail(where + "unknown DATA format " + quote_text(data_kind) + " (expected ascii or binary)");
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
    if (!parse_u64(sizes[i], s) || (s != 1 && s != 2 && s != 4 && s != 8))
      fail("PCD field " + quote_text(f.name) + ": SIZE " + quote_text(sizes[i]) + " is not 1, 2, 4 or 8");
    f.size = static_cast<int>(s);
    if (types[i].size() != 1 || (types[i][0] != 'F' && types[i][0] != 'U' && types[i][0] != 'I'))
      fail("PCD field " + quote_text(f.name) + ": TYPE " + quote_text(types[i]) + " is not F, U or I");
    f.type = types[i][0];
    if (f.type == 'F' && f.size != 4 && f.size != 8)
      fail("PCD field " + quote_text(f.name) + ": TYPE F needs SIZE 4 or 8");
    if (have[4] && (!parse_u64(counts[i], f.count) || f.count == 0 || f.count > (1u << 20)))
      fail("PCD field " + quote_text(f.name) + ": COUNT " + quote_text(counts[i]) + " is not a positive integer");
    f.offset = stride;
    f.first = values_per_point;
    stride += static_cast<std::size_t>(f.size) * f.count;
    values_per_point += f.count;
    auto claim = [&](int& slot) {
      if (slot >= 0) fail("PCD field " + quote_text(f.name) + " appears twice");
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
      fail("PCD field " + quote_text(fields[i].name) + " must be a single float (TYPE F, COUNT 1)");
  }
  const bool has_normals = inx >= 0 || iny >= 0 || inz >= 0;
  if (has_normals && (inx < 0 || iny < 0 || inz < 0))
    fail("PCD FIELDS have some but not all of normal_x normal_y normal_z");
  if (irgb >= 0 && (fields[irgb].size != 4 || fields[irgb].count != 1 || fields[irgb].type == 'I'))
    fail("PCD field " + quote_text(fields[irgb].name) + " must be 4 bytes (TYPE F or U, COUNT 1)");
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
        if (!parse_double(tb[t], te[t], v))
          fail(where() + quote_text(std::string(tb[t], te[t])) + " is not a number (field " + fields[f].name + ")");
        return static_cast<float>(v);
      };
      cloud.points[i] = Eigen::Vector3f(num(ix), num(iy), num(iz));
      if (has_normals) cloud.normals[i] = Eigen::Vector3f(num(inx), num(iny), num(inz));
      if (irgb >= 0) {
        const std::size_t t = fields[irgb].first;
        const std::string s(tb[t], te[t]);
        std::uint64_t w = 0;
        double d = 0.0;
        if (parse_u64(s, w) && w <= 0xffffffffULL) {
          // PCL writes the packed word as an unsigned integer.
        } else if (fields[irgb].type == 'F' && parse_double(s, d)) {
          const float f = static_cast<float>(d);
          std::uint32_t u;
          std::memcpy(&u, &f, 4);
          w = u;
        } else {
          fail(where() + quote_text(s) + " is not a packed colour (field " + fields[irgb].name + ")");
        }
        cloud.colors[i] = word_to_rgb(static_cast<std::uint32_t>(w));
      }
      ++i;
    }
    if (i < n)
      fail("PCD ascii data truncated: found " + std::to_string(i) + " of " + std::to_string(points) + " points");
  }
  for (std::size_t c = 0; c < comments.size(); ++c) cloud.comment += (c ? "\n" : "") + comments[c];
  if (have[7] && !is_default_viewpoint(vp_t, vp_q)) {
    cloud.has_viewpoint = true;
    cloud.viewpoint_position = vp_t;
    cloud.viewpoint_orientation = vp_q;
  }
  validate_point_cloud(path, cloud);
  return cloud;
}

// ----- PLY ----------------------------------------------------------------------------------

bool ply_type_from_name(const std::string& s, ply::Type& t) {
  using ply::Type;
  static const std::pair<const char*, Type> names[] = {
      {"char", Type::kInt8},     {"int8", Type::kInt8},     {"uchar", Type::kUInt8},
      {"uint8", Type::kUInt8},   {"short", Type::kInt16},   {"int16", Type::kInt16},
      {"ushort", Type::kUInt16}, {"uint16", Type::kUInt16}, {"int", Type::kInt32},
      {"int32", Type::kInt32},   {"uint", Type::kUInt32},   {"uint32", Type::kUInt32},
      {"float", Type::kFloat32}, {"float32", Type::kFloat32}, {"double", Type::kFloat64},
      {"float64", Type::kFloat64}};
  for (const auto& [n, ty] : names)
    if (s == n) {
      t = ty;
      return true;
    }
  return false;
}

bool is_integer_type(ply::Type t) { return t != ply::Type::kFloat32 && t != ply::Type::kFloat64; }

double integer_min(ply::Type t) {
  switch (t) {
    case ply::Type::kInt8: return -128.0;
    case ply::Type::kInt16: return -32768.0;
    case ply::Type::kInt32: return -2147483648.0;
    default: return 0.0;
  }
}

double integer_max(ply::Type t) {
  switch (t) {
    case ply::Type::kInt8: return 127.0;
    case ply::Type::kUInt8: return 255.0;
    case ply::Type::kInt16: return 32767.0;
    case ply::Type::kUInt16: return 65535.0;
    case ply::Type::kInt32: return 2147483647.0;
    default: return 4294967295.0;
  }
}

double decode(const char* p, ply::Type t, bool swap) {
  char b[8];
  const std::size_t n = ply::type_size(t);
  std::memcpy(b, p, n);
  if (swap) std::reverse(b, b + n);
  switch (t) {
    case ply::Type::kInt8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
    case ply::Type::kUInt8: { std::uint8_t v; std::memcpy(&v, b, 1); return v; }
    case ply::Type::kInt16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
    case ply::Type::kUInt16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
    case ply::Type::kInt32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
    case ply::Type::kUInt32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
    case ply::Type::kFloat32: { float v; std::memcpy(&v, b, 4); return v; }
    default: { double v; std::memcpy(&v, b, 8); return v; }
  }
}

PointCloud read_ply_cloud(const std::string& path, const std::string& bytes) {
  const ply::File f = ply::parse(path, bytes);
  const ply::ElementData* v = f.find("vertex");
  if (!v) throw InputError(path, "PLY has no 'vertex' element");
  if (v->element.count == 0) throw InputError(path, "empty point cloud (PLY element vertex 0)");
  auto scalar = [&](std::initializer_list<const char*> names) -> int {
    for (const char* nm : names) {
      const int i = v->element.property_index(nm);
      if (i >= 0) {
        if (v->element.properties[static_cast<std::size_t>(i)].is_list)
          throw InputError(path, std::string("PLY vertex property '") + nm + "' is a list, expected a scalar");
        return i;
      }
    }
    return -1;
  };
  const int ix = scalar({"x"}), iy = scalar({"y"}), iz = scalar({"z"});
  if (ix < 0 || iy < 0 || iz < 0) throw InputError(path, "PLY vertex element lacks x, y and z");
  const int inx = scalar({"nx", "normal_x"}), iny = scalar({"ny", "normal_y"}), inz = scalar({"nz", "normal_z"});
  const int ir = scalar({"red", "r", "diffuse_red"}), ig = scalar({"green", "g", "diffuse_green"}),
            ib = scalar({"blue", "b", "diffuse_blue"});
  const bool has_n = inx >= 0 || iny >= 0 || inz >= 0;
  if (has_n && (inx < 0 || iny < 0 || inz < 0))
    throw InputError(path, "PLY vertex element has some but not all of nx ny nz");
  const bool has_c = ir >= 0 || ig >= 0 || ib >= 0;
  if (has_c && (ir < 0 || ig < 0 || ib < 0))
    throw InputError(path, "PLY vertex element has some but not all of red green blue");

  PointCloud cloud;
  const std::size_t n = v->element.count;
  const auto& col = v->columns;
  auto val = [&](int p, std::size_t i) { return col[static_cast<std::size_t>(p)].values[i]; };
  cloud.points.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    cloud.points[i] = Eigen::Vector3f(float(val(ix, i)), float(val(iy, i)), float(val(iz, i)));
  if (has_n) {
    cloud.normals.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      cloud.normals[i] = Eigen::Vector3f(float(val(inx, i)), float(val(iny, i)), float(val(inz, i)));
  }
  if (has_c) {
    cloud.colors.resize(n);
    const bool unit = !is_integer_type(v->element.properties[static_cast<std::size_t>(ir)].type);
    auto chan = [&](int p, std::size_t i) {
      double x = val(p, i);
      if (!std::isfinite(x)) throw InputError(path, "PLY vertex " + std::to_string(i) + " has a non-finite colour");
      if (unit) x *= 255.0;
      return static_cast<std::uint8_t>(std::clamp(std::lround(x), 0L, 255L));
    };
    for (std::size_t i = 0; i < n; ++i) cloud.colors[i] = {chan(ir, i), chan(ig, i), chan(ib, i)};
  }
  std::vector<std::string> other;
  for (const auto& c : f.comments) {
    const auto tok = split_ws(c);
    if (!tok.empty() && tok[0] == "viewpoint") {
      std::string why;
      if (!parse_viewpoint(tok, 1, cloud.viewpoint_position, cloud.viewpoint_orientation, why))
        throw InputError(path, "malformed 'comment viewpoint' line: " + why);
      cloud.has_viewpoint = true;
    } else {
      other.push_back(c);
    }
  }
  for (std::size_t c = 0; c < other.size(); ++c) cloud.comment += (c ? "\n" : "") + other[c];
  validate_point_cloud(path, cloud);
  return cloud;
}

}  // namespace

// ----- public -------------------------------------------------------------------------------

std::string read_file_bytes(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, "is a directory, not a file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, "cannot open for reading (missing or unreadable)");
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) throw InputError(path, "read error");
  return bytes;
}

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
  for (const auto& line : split_lines(cloud.comment)) out += line.empty() ? "#\n" : "# " + line + "\n";
  out += "VERSION 0.7\nFIELDS x y z";
  if (rgb) out += " rgb";
  if (nrm) out += " normal_x normal_y normal_z";
  // The packed colour is a float in binary files (as PCL's PointXYZRGB) and an unsigned
  // integer in ascii files (as PCL writes it: the float bit patterns are denormals).
  std::string type_line = "\nTYPE F F F";
  if (rgb) type_line += binary ? " F" : " U";
  if (nrm) type_line += " F F F";
  out += "\nSIZE" + repeat("4") + type_line + "\nCOUNT" + repeat("1") + "\n";
  out += "WIDTH " + std::to_string(n) + "\nHEIGHT 1\nVIEWPOINT " + viewpoint_numbers(cloud) + "\n";
  out += "POINTS " + std::to_string(n) + "\nDATA " + (binary ? "binary" : "ascii") + "\n";
  if (binary) {
    out.reserve(out.size() + n * 4 * static_cast<std::size_t>(nf));
    for (std::size_t i = 0; i < n; ++i) {
      const auto& p = cloud.points[i];
      append_binary(out, p.x());
      append_binary(out, p.y());
      append_binary(out, p.z());
      if (rgb) append_binary(out, rgb_to_float(cloud.colors[i]));
      if (nrm) {
        append_binary(out, cloud.normals[i].x());
        append_binary(out, cloud.normals[i].y());
        append_binary(out, cloud.normals[i].z());
      }
    }
  } else {
    out.reserve(out.size() + n * 12 * static_cast<std::size_t>(nf));
    for (std::size_t i = 0; i < n; ++i) {
      const auto& p = cloud.points[i];
      for (int k = 0; k < 3; ++k) {
        if (k) out += ' ';
        append_number(out, p[k]);
      }
      if (rgb) {
        const auto& c = cloud.colors[i];
        out += ' ';
        out += std::to_string((std::uint32_t(c[0]) << 16) | (std::uint32_t(c[1]) << 8) | std::uint32_t(c[2]));
      }
      if (nrm)
        for (int k = 0; k < 3; ++k) {
          out += ' ';
          append_number(out, cloud.normals[i][k]);
        }
      out += '\n';
    }
  }
  write_bytes_atomic(path, out, force);
}

void write_ply(const std::string& path, const PointCloud& cloud, bool binary, bool force) {
  validate_point_cloud(path, cloud);
  check_output_writable(path, force);
  const bool rgb = cloud.has_colors(), nrm = cloud.has_normals();
  const std::size_t n = cloud.size();
  std::string out = std::string("ply\nformat ") + (binary ? "binary_little_endian" : "ascii") + " 1.0\n";
  for (const auto& line : split_lines(cloud.comment)) out += "comment " + line + "\n";
  if (cloud.has_viewpoint) out += "comment viewpoint " + viewpoint_numbers(cloud) + "\n";
  out += "element vertex " + std::to_string(n) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  if (nrm) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (rgb) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out += "end_header\n";
  if (binary) {
    out.reserve(out.size() + n * (12 + (nrm ? 12 : 0) + (rgb ? 3 : 0)));
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) append_binary(out, cloud.points[i][k]);
      if (nrm)
        for (int k = 0; k < 3; ++k) append_binary(out, cloud.normals[i][k]);
      if (rgb) out.append(reinterpret_cast<const char*>(cloud.colors[i].data()), 3);
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) {
        if (k) out += ' ';
        append_number(out, cloud.points[i][k]);
      }
      if (nrm)
        for (int k = 0; k < 3; ++k) {
          out += ' ';
          append_number(out, cloud.normals[i][k]);
        }
      if (rgb)
        for (int k = 0; k < 3; ++k) {
          out += ' ';
          out += std::to_string(cloud.colors[i][k]);
        }
      out += '\n';
    }
  }
  write_bytes_atomic(path, out, force);
}

void write_point_cloud(const std::string& path, const PointCloud& cloud, bool binary, bool force) {
  const std::string ext = file_extension(path);
  if (ext == "pcd") return write_pcd(path, cloud, binary, force);
  if (ext == "ply") return write_ply(path, cloud, binary, force);
  throw UsageError(path + ": unknown point-cloud extension (use .pcd or .ply)");
}

PointCloud read_point_cloud(const std::string& path) {
  const std::string bytes = read_file_bytes(path);
  if (bytes.empty()) throw InputError(path, "empty file (not a PCD or PLY point cloud)");
  if (ply::looks_like_ply(bytes)) return read_ply_cloud(path, bytes);
  // PCD: a '#' banner or a header keyword first.
  const std::size_t b = bytes.find_first_not_of(" \t\r\n");
  if (b != std::string::npos &&
      (bytes[b] == '#' || bytes.compare(b, 7, "VERSION") == 0 || bytes.compare(b, 6, "FIELDS") == 0))
    return read_pcd(path, bytes);
  throw InputError(path, "unknown point-cloud format (expected a PCD or PLY file)");
}

// ----- general PLY reader -------------------------------------------------------------------

namespace ply {

int Element::property_index(const std::string& n) const {
  for (std::size_t i = 0; i < properties.size(); ++i)
    if (properties[i].name == n) return static_cast<int>(i);
  return -1;
}

const ElementData* File::find(const std::string& n) const {
  for (const auto& e : elements)
    if (e.element.name == n) return &e;
  return nullptr;
}

const char* type_name(Type t) {
  static const char* const names[] = {"char", "uchar", "short", "ushort", "int", "uint", "float", "double"};
  return names[static_cast<int>(t)];
}

std::size_t type_size(Type t) {
  static const std::size_t sizes[] = {1, 1, 2, 2, 4, 4, 4, 8};
  return sizes[static_cast<int>(t)];
}

bool looks_like_ply(const std::string& bytes) {
  return bytes.compare(0, 4, "ply\n") == 0 || bytes.compare(0, 5, "ply\r\n") == 0;
}

File parse(const std::string& path, const std::string& bytes) {
  auto fail = [&](const std::string& why) -> void { throw InputError(path, why); };
  if (!looks_like_ply(bytes)) fail("not a PLY file (the first line is not 'ply')");
  File file;
  std::vector<Element> elements;
  bool have_format = false;
  std::size_t pos = bytes.find('\n') + 1;
  int line_no = 1;
  for (;;) {
    const std::size_t e = bytes.find('\n', pos);
    if (e == std::string::npos) fail("PLY header has no end_header line (truncated header)");
    std::string line = bytes.substr(pos, e - pos);
    pos = e + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = "PLY header line " + std::to_string(line_no) + ": ";
    if (!printable(line)) fail(where + "contains binary data (corrupt header)");
    const auto tok = split_ws(line);
    if (tok.empty()) continue;
    const std::string& key = tok[0];
    if (key == "end_header") {
      if (tok.size() != 1) fail(where + "unexpected text after end_header");
      break;
    } else if (key == "comment") {
      const std::size_t b = line.find("comment") + 7;
      std::string c = line.substr(b);
      if (!c.empty() && (c[0] == ' ' || c[0] == '\t')) c.erase(0, 1);
      file.comments.push_back(c);
    } else if (key == "obj_info") {
      continue;
    } else if (key == "format") {
      if (have_format) fail(where + "duplicate format line");
      if (!elements.empty()) fail(where + "format line after an element");
      if (tok.size() != 3) fail(where + "format line must be 'format <kind> 1.0'");
      if (tok[1] == "ascii") file.format = Format::kAscii;
      else if (tok[1] == "binary_little_endian") file.format = Format::kBinaryLittleEndian;
      else if (tok[1] == "binary_big_endian") file.format = Format::kBinaryBigEndian;
      else fail(where + "unknown PLY format " + quote_text(tok[1]));
      if (tok[2] != "1.0" && tok[2] != "1") fail(where + "unsupported PLY version " + quote_text(tok[2]));
      have_format = true;
    } else if (key == "element") {
      if (!have_format) fail(where + "element before the format line");
      std::uint64_t count = 0;
      if (tok.size() != 3 || !parse_u64(tok[2], count) || count > (std::uint64_t(1) << 40))
        fail(where + "element line must be 'element <name> <count>'");
      for (const auto& el : elements)
        if (el.name == tok[1]) fail(where + "duplicate element " + quote_text(tok[1]));
      elements.push_back({tok[1], static_cast<std::size_t>(count), {}});
    } else if (key == "property") {
      if (elements.empty()) fail(where + "property before any element");
      Property p;
      if (tok.size() == 5 && tok[1] == "list") {
        p.is_list = true;
        if (!ply_type_from_name(tok[2], p.count_type) || !is_integer_type(p.count_type))
          fail(where + "list count type " + quote_text(tok[2]) + " is not an integer type");
        if (!ply_type_from_name(tok[3], p.type)) fail(where + "unknown property type " + quote_text(tok[3]));
        p.name = tok[4];
      } else if (tok.size() == 3) {
        if (!ply_type_from_name(tok[1], p.type)) fail(where + "unknown property type " + quote_text(tok[1]));
        p.name = tok[2];
      } else {
        fail(where + "property line must be 'property <type> <name>' or 'property list <type> <type> <name>'");
      }
      if (elements.back().property_index(p.name) >= 0)
        fail(where + "duplicate property " + quote_text(p.name) + " in element " + quote_text(elements.back().name));
      elements.back().properties.push_back(p);
    } else {
      fail(where + "unknown header keyword " + quote_text(key));
    }
  }
  if (!have_format) fail("PLY header has no format line");
  for (const auto& el : elements)
    if (el.count > 0 && el.properties.empty()) fail("PLY element " + quote_text(el.name) + " has no properties");

  const char* const data = bytes.data();
  const std::size_t end = bytes.size();
  if (file.format != Format::kAscii) {
    const bool swap = file.format == Format::kBinaryBigEndian;
    for (const auto& el : elements) {
      ElementData ed{el, std::vector<Column>(el.properties.size())};
      std::size_t min_row = 0;
      for (const auto& p : el.properties) min_row += type_size(p.is_list ? p.count_type : p.type);
      if (min_row > 0 && el.count > (end - pos) / min_row)
        fail("PLY data truncated: element " + quote_text(el.name) + " needs at least " +
             std::to_string(static_cast<double>(el.count) * static_cast<double>(min_row)) +
             " more bytes, the file has " + std::to_string(end - pos));
      for (std::size_t k = 0; k < el.properties.size(); ++k) {
        if (el.properties[k].is_list) {
          ed.columns[k].offsets.reserve(el.count + 1);
          ed.columns[k].offsets.push_back(0);
          ed.columns[k].values.reserve(el.count * 3);
        } else {
          ed.columns[k].values.reserve(el.count);
        }
      }
      for (std::size_t r = 0; r < el.count; ++r) {
        for (std::size_t k = 0; k < el.properties.size(); ++k) {
          const Property& p = el.properties[k];
          Column& c = ed.columns[k];
          auto truncated = [&]() {
            fail("PLY data truncated in element " + quote_text(el.name) + " row " + std::to_string(r) +
                 " (property " + quote_text(p.name) + ")");
          };
          if (!p.is_list) {
            const std::size_t s = type_size(p.type);
            if (end - pos < s) truncated();
            c.values.push_back(decode(data + pos, p.type, swap));
            pos += s;
          } else {
            const std::size_t cs = type_size(p.count_type), is = type_size(p.type);
            if (end - pos < cs) truncated();
            const double cnt = decode(data + pos, p.count_type, swap);
            pos += cs;
            if (cnt < 0) fail("PLY element " + quote_text(el.name) + " row " + std::to_string(r) + ": negative list length");
            const std::size_t m = static_cast<std::size_t>(cnt);
            if (m > (end - pos) / is) truncated();
            for (std::size_t j = 0; j < m; ++j, pos += is) c.values.push_back(decode(data + pos, p.type, swap));
            c.offsets.push_back(c.values.size());
          }
        }
      }
      file.elements.push_back(std::move(ed));
    }
    if (pos != end)
      fail("PLY binary data size mismatch: " + std::to_string(end - pos) + " bytes after the last element");
    return file;
  }

  // ASCII: one row per line.
  int line = line_no;  // the end_header line
  auto skip_blank = [&]() {  // spaces, tabs, CR
    while (pos < end && (data[pos] == ' ' || data[pos] == '\t' || data[pos] == '\r')) ++pos;
  };
  for (const auto& el : elements) {
    ElementData ed{el, std::vector<Column>(el.properties.size())};
    // Every value takes at least two characters (a digit and a separator).
    const std::size_t min_row = 2 * el.properties.size();
    if (el.count > 0 && el.count > (end - pos + 1) / min_row)
      fail("PLY ascii data truncated: element " + quote_text(el.name) + " has " + std::to_string(el.count) +
           " rows but only " + std::to_string(end - pos) + " bytes remain");
    for (std::size_t k = 0; k < el.properties.size(); ++k) {
      if (el.properties[k].is_list) ed.columns[k].offsets.push_back(0);
      else ed.columns[k].values.reserve(el.count);
    }
    for (std::size_t r = 0; r < el.count; ++r) {
      // Start of a row: skip blank lines.
      for (;;) {
        skip_blank();
        if (pos < end && data[pos] == '\n') {
          ++pos;
          ++line;
          continue;
        }
        break;
      }
      ++line;
      auto where = [&]() {
        return "PLY line " + std::to_string(line) + " (element " + quote_text(el.name) + " row " + std::to_string(r) + "): ";
      };
      if (pos >= end)
        fail("PLY ascii data truncated: element " + quote_text(el.name) + " ends after " + std::to_string(r) +
             " of " + std::to_string(el.count) + " rows");
      auto next_value = [&](Type t, const std::string& what) -> double {
        skip_blank();
        if (pos >= end || data[pos] == '\n') fail(where() + "too few values (missing " + what + ")");
        const std::size_t b = pos;
        while (pos < end && data[pos] != ' ' && data[pos] != '\t' && data[pos] != '\r' && data[pos] != '\n') ++pos;
        double v;
        if (!parse_double(data + b, data + pos, v))
          fail(where() + quote_text(std::string(data + b, data + pos)) + " is not a number (" + what + ")");
        if (is_integer_type(t) && (v != std::floor(v) || v < integer_min(t) || v > integer_max(t)))
          fail(where() + quote_text(std::string(data + b, data + pos)) + " is not a valid " + type_name(t) + " (" + what + ")");
        return v;
      };
      for (std::size_t k = 0; k < el.properties.size(); ++k) {
        const Property& p = el.properties[k];
        Column& c = ed.columns[k];
        if (!p.is_list) {
          c.values.push_back(next_value(p.type, p.name));
        } else {
          const double cnt = next_value(p.count_type, p.name + " count");
          if (cnt < 0) fail(where() + "negative list length");
          for (std::size_t j = 0; j < static_cast<std::size_t>(cnt); ++j) c.values.push_back(next_value(p.type, p.name));
          c.offsets.push_back(c.values.size());
        }
      }
      skip_blank();
      if (pos < end && data[pos] != '\n') fail(where() + "more values than the properties of the element");
      if (pos < end) ++pos;
    }
    file.elements.push_back(std::move(ed));
  }
  for (; pos < end; ++pos)
    if (data[pos] != ' ' && data[pos] != '\t' && data[pos] != '\r' && data[pos] != '\n')
      fail("PLY ascii data has more rows than the header declares (size mismatch)");
  return file;
}

}  // namespace ply
}  // namespace robus::io
