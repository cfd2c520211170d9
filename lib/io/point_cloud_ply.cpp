// PLY 1.0: the general reader (shared with the mesh reader, io/mesh_io.h), the point-cloud reader
// on top of it and the point-cloud writer.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <string>
#include <vector>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "io/point_cloud.h"
#include "io/point_cloud_detail.h"
#include "io/text_util.h"

namespace robus::io {
namespace {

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

}  // namespace

namespace detail {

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
    const auto tok = text::split_ws(c);
    if (!tok.empty() && tok[0] == "viewpoint") {
      std::string why;
      if (!parse_viewpoint(tok, 1, cloud.viewpoint_position, cloud.viewpoint_orientation, why))
        throw InputError(path, "malformed 'comment viewpoint' line: " + why);
      cloud.has_viewpoint = true;
    } else {
      other.push_back(c);
    }
  }
  cloud.comment = text::join_lines(other);
  validate_point_cloud(path, cloud);
  return cloud;
}

}  // namespace detail

void write_ply(const std::string& path, const PointCloud& cloud, bool binary, bool force) {
  validate_point_cloud(path, cloud);
  check_output_writable(path, force);
  const bool rgb = cloud.has_colors(), nrm = cloud.has_normals();
  const std::size_t n = cloud.size();
  std::string out = std::string("ply\nformat ") + (binary ? "binary_little_endian" : "ascii") + " 1.0\n";
  for (const auto& line : text::split_lines(cloud.comment)) out += "comment " + line + "\n";
  if (cloud.has_viewpoint) out += "comment viewpoint " + detail::viewpoint_numbers(cloud) + "\n";
  out += "element vertex " + std::to_string(n) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  if (nrm) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (rgb) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out += "end_header\n";
  if (binary) {
    out.reserve(out.size() + n * (12 + (nrm ? 12 : 0) + (rgb ? 3 : 0)));
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) text::append_binary(out, cloud.points[i][k]);
      if (nrm)
        for (int k = 0; k < 3; ++k) text::append_binary(out, cloud.normals[i][k]);
      if (rgb) out.append(reinterpret_cast<const char*>(cloud.colors[i].data()), 3);
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) {
        if (k) out += ' ';
        text::append_number(out, cloud.points[i][k]);
      }
      if (nrm)
        for (int k = 0; k < 3; ++k) {
          out += ' ';
          text::append_number(out, cloud.normals[i][k]);
        }
      if (rgb)
        for (int k = 0; k < 3; ++k) {
          out += ' ';
          out += std::to_string(cloud.colors[i][k]);
        }
      out += '\n';
    }
  }
  detail::write_cloud_bytes(path, out, force);
}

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
    if (!text::printable(line)) fail(where + "contains binary data (corrupt header)");
    const auto tok = text::split_ws(line);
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
      else fail(where + "unknown PLY format " + text::quote(tok[1]));
      if (tok[2] != "1.0" && tok[2] != "1") fail(where + "unsupported PLY version " + text::quote(tok[2]));
      have_format = true;
    } else if (key == "element") {
      if (!have_format) fail(where + "element before the format line");
      std::uint64_t count = 0;
      if (tok.size() != 3 || !text::parse_u64(tok[2], count) || count > (std::uint64_t(1) << 40))
        fail(where + "element line must be 'element <name> <count>'");
      for (const auto& el : elements)
        if (el.name == tok[1]) fail(where + "duplicate element " + text::quote(tok[1]));
      elements.push_back({tok[1], static_cast<std::size_t>(count), {}});
    } else if (key == "property") {
      if (elements.empty()) fail(where + "property before any element");
      Property p;
      if (tok.size() == 5 && tok[1] == "list") {
        p.is_list = true;
        if (!ply_type_from_name(tok[2], p.count_type) || !is_integer_type(p.count_type))
          fail(where + "list count type " + text::quote(tok[2]) + " is not an integer type");
        if (!ply_type_from_name(tok[3], p.type)) fail(where + "unknown property type " + text::quote(tok[3]));
        p.name = tok[4];
      } else if (tok.size() == 3) {
        if (!ply_type_from_name(tok[1], p.type)) fail(where + "unknown property type " + text::quote(tok[1]));
        p.name = tok[2];
      } else {
        fail(where + "property line must be 'property <type> <name>' or 'property list <type> <type> <name>'");
      }
      if (elements.back().property_index(p.name) >= 0)
        fail(where + "duplicate property " + text::quote(p.name) + " in element " + text::quote(elements.back().name));
      elements.back().properties.push_back(p);
    } else {
      fail(where + "unknown header keyword " + text::quote(key));
    }
  }
  if (!have_format) fail("PLY header has no format line");
  for (const auto& el : elements)
    if (el.count > 0 && el.properties.empty()) fail("PLY element " + text::quote(el.name) + " has no properties");

  const char* const data = bytes.data();
  const std::size_t end = bytes.size();
  if (file.format != Format::kAscii) {
    const bool swap = file.format == Format::kBinaryBigEndian;
    for (const auto& el : elements) {
      ElementData ed{el, std::vector<Column>(el.properties.size())};
      std::size_t min_row = 0;
      for (const auto& p : el.properties) min_row += type_size(p.is_list ? p.count_type : p.type);
      if (min_row > 0 && el.count > (end - pos) / min_row)
        fail("PLY data truncated: element " + text::quote(el.name) + " needs at least " +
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
            fail("PLY data truncated in element " + text::quote(el.name) + " row " + std::to_string(r) +
                 " (property " + text::quote(p.name) + ")");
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
            if (cnt < 0)
              fail("PLY element " + text::quote(el.name) + " row " + std::to_string(r) + ": negative list length");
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
      fail("PLY ascii data truncated: element " + text::quote(el.name) + " has " + std::to_string(el.count) +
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
        return "PLY line " + std::to_string(line) + " (element " + text::quote(el.name) + " row " + std::to_string(r) +
               "): ";
      };
      if (pos >= end)
        fail("PLY ascii data truncated: element " + text::quote(el.name) + " ends after " + std::to_string(r) +
             " of " + std::to_string(el.count) + " rows");
      auto next_value = [&](Type t, const std::string& what) -> double {
        skip_blank();
        if (pos >= end || data[pos] == '\n') fail(where() + "too few values (missing " + what + ")");
        const std::size_t b = pos;
        while (pos < end && data[pos] != ' ' && data[pos] != '\t' && data[pos] != '\r' && data[pos] != '\n') ++pos;
        double v;
        if (!text::parse_double(data + b, data + pos, v))
          fail(where() + text::quote(std::string(data + b, data + pos)) + " is not a number (" + what + ")");
        if (is_integer_type(t) && (v != std::floor(v) || v < integer_min(t) || v > integer_max(t)))
          fail(where() + text::quote(std::string(data + b, data + pos)) + " is not a valid " + type_name(t) + " (" +
               what + ")");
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
