// PCD (PCL's format) through PCL itself: the reader and the writer.
//
// Reading: robus parses and checks the header and the body's size first (every field, WIDTH x
// HEIGHT against POINTS and against the bytes in the file, the compressed block's lengths), and
// only then lets PCL's PCDReader decode the body from memory, so a malformed file is an InputError
// naming the file and PCL never sees sizes that could make it allocate, read out of bounds or
// hang. What PCL decoded is cross-checked against the header before it is used. Points whose x, y
// and z are all NaN (PCL's "no depth", e.g. in organized clouds) are dropped; a point with only
// some coordinates NaN, or an infinite one, is a corrupt file.
//
// Writing: PCL generates the header (and the whole binary_compressed file); robus adds its comment
// lines, states the viewpoint with exact decimals, writes ascii numbers as shortest exact decimals
// and writes the file atomically.
//
// PCL's headers stay in this file (they are heavy): the public interface is io/point_cloud.h.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "core/log.h"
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
        if (nv != 1 || (tok[1] != "0.7" && tok[1] != ".7" && tok[1] != "0.6" && tok[1] != ".6" &&
                        tok[1] != "0.5" && tok[1] != ".5"))
          fail(where + "unsupported PCD VERSION " + text::quote(nv ? tok[1] : "") + " (expected .5, .6 or 0.7)");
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
        if (data_kind != "ascii" && data_kind != "binary" && data_kind != "binary_compressed")
          fail(where + "unknown DATA format " + text::quote(data_kind) +
               " (expected ascii, binary or binary_compressed)");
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
  } else if (data_kind == "binary_compressed") {
    // Two uint32 (compressed and uncompressed size), then the LZF block of the fields stored one
    // after the other (PCL's layout).
    if (remaining < 8) fail("PCD binary_compressed data truncated: no compressed-size words after the header");
    std::uint32_t csize = 0, usize = 0;
    std::memcpy(&csize, bytes.data() + pos, 4);
    std::memcpy(&usize, bytes.data() + pos + 4, 4);
    if (stride != 0 && n > std::numeric_limits<std::uint32_t>::max() / stride)
      fail("PCD binary_compressed: " + std::to_string(points) + " points of " + std::to_string(stride) +
           " bytes exceed the format's 4 GiB limit");
    if (usize != n * stride)
      fail("PCD binary_compressed size mismatch: the header's " + std::to_string(points) + " points of " +
           std::to_string(stride) + " bytes need " + std::to_string(n * stride) +
           " uncompressed bytes, the data says " + std::to_string(usize));
    if (csize == 0 || csize > remaining - 8)
      fail("PCD binary_compressed data truncated or corrupt: compressed length " + std::to_string(csize) +
           ", the file has " + std::to_string(remaining - 8) + " bytes after the size words");
    // LZF expands at most about 100-fold (a back reference of 264 bytes costs 3 bytes).
    if (usize / 120 > csize)
      fail("PCD binary_compressed data corrupt: " + std::to_string(csize) + " compressed bytes cannot hold " +
           std::to_string(usize) + " bytes");
    for (std::size_t k = pos + 8 + csize; k < bytes.size(); ++k)
      if (bytes[k] != '\0')
        fail("PCD binary_compressed size mismatch: data after the compressed block of " + std::to_string(csize) +
             " bytes");
  } else {
    if (n > (remaining + 1) / (2 * values_per_point))
      fail("PCD ascii data truncated: " + std::to_string(points) + " points cannot fit in " +
           std::to_string(remaining) + " bytes");
    // Lines and values are counted here, and the values robus uses must be numbers: PCL would skip
    // a short line or read a word as NaN.
    const char* p = bytes.data() + pos;
    const char* end = bytes.data() + bytes.size();
    std::size_t i = 0;
    int data_line = line_no;
    std::vector<const char*> tb(values_per_point), te(values_per_point);
    while (p < end) {
      const char* le = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
      if (!le) le = end;
      ++data_line;
      std::size_t nt = 0;
      const char* q = p;
      while (q < le) {
        while (q < le && (*q == ' ' || *q == '\t' || *q == '\r')) ++q;
        if (q >= le) break;
        const char* b = q;
        while (q < le && *q != ' ' && *q != '\t' && *q != '\r') ++q;
        if (nt < values_per_point) { tb[nt] = b; te[nt] = q; }
        ++nt;
      }
      p = le + (le < end ? 1 : 0);
      if (nt == 0) continue;
      auto where = [&]() { return "PCD line " + std::to_string(data_line) + ": "; };
      if (i >= n) fail(where() + "more data than POINTS " + std::to_string(points) + " (size mismatch)");
      if (nt != values_per_point)
        fail(where() + "expected " + std::to_string(values_per_point) + " values, found " + std::to_string(nt));
      for (int f : {ix, iy, iz, irgb, inx, iny, inz}) {
        if (f < 0) continue;
        const std::size_t t = fields[f].first;
        double v;
        if (!text::parse_double(tb[t], te[t], v))
          fail(where() + text::quote(std::string(tb[t], te[t])) + " is not a number (field " + fields[f].name + ")");
      }
      ++i;
    }
    if (i < n)
      fail("PCD ascii data truncated: found " + std::to_string(i) + " of " + std::to_string(points) + " points");
  }

  // The header and sizes are sound: PCL decodes the body.
  pcl::PCLPointCloud2 blob;
  try {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // robus reports the problems itself
    pcl::PCDReader reader;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0, data_type = 0;
    unsigned int data_idx = 0;
    std::istringstream in(bytes);
    if (reader.readHeader(in, blob, origin, orientation, version, data_type, data_idx) != 0)
      fail("PCL could not read the PCD header");
    const int expected_type = data_kind == "ascii" ? 0 : data_kind == "binary" ? 1 : 2;
    if (data_type != expected_type || blob.width != width || blob.height != height ||
        blob.point_step != stride || blob.data.size() != n * stride)
      fail("PCL reads the PCD header differently (WIDTH, HEIGHT, fields or DATA)");
    if (data_idx != pos) fail("PCL reads the PCD header differently (where the data starts)");
    int rc = 0;
    if (data_type == 0) {
      in.clear();
      in.seekg(static_cast<std::streamoff>(data_idx));  // as PCL's own file reader does
      rc = reader.readBodyASCII(in, blob, version);
    } else {
      rc = reader.readBodyBinary(reinterpret_cast<const unsigned char*>(bytes.data()), blob, version,
                                 data_type == 2, data_idx);
    }
    if (rc != 0) fail("PCL could not decode the PCD " + data_kind + " data (corrupt file)");
    if (blob.data.size() != n * stride || blob.point_step != stride)
      fail("PCL decoded " + std::to_string(blob.data.size()) + " bytes of PCD data, the header needs " +
           std::to_string(n * stride));
  } catch (const pcl::PCLException& e) {
    fail(std::string("PCL could not read the PCD file: ") + e.what());
  }

  // PCL's fields (the same order and offsets as the header's).
  std::vector<std::size_t> offset(nf);
  for (std::size_t k = 0; k < nf; ++k) {
    if (k >= blob.fields.size() || blob.fields[k].name != fields[k].name || blob.fields[k].offset != fields[k].offset)
      fail("PCL reads the PCD fields differently from the header");
    offset[k] = blob.fields[k].offset;
  }
  cloud.points.reserve(n);
  if (irgb >= 0) cloud.colors.reserve(n);
  if (has_normals) cloud.normals.reserve(n);
  std::size_t no_depth = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const char* rec = reinterpret_cast<const char*>(blob.data.data()) + i * stride;
    auto get = [&](int f) { return static_cast<float>(read_scalar(rec + offset[f], fields[f].size, fields[f].type)); };
    const Eigen::Vector3f p(get(ix), get(iy), get(iz));
    if (!p.allFinite()) {
      if (std::isnan(p.x()) && std::isnan(p.y()) && std::isnan(p.z())) {
        ++no_depth;  // PCL's invalid point (no depth)
        continue;
      }
      fail("point " + std::to_string(i) + " is not finite (NaN or inf coordinates)");
    }
    cloud.points.push_back(p);
    if (has_normals) cloud.normals.emplace_back(get(inx), get(iny), get(inz));
    if (irgb >= 0) {
      std::uint32_t w;
      std::memcpy(&w, rec + offset[irgb], 4);
      cloud.colors.push_back(word_to_rgb(w));
    }
  }
  if (cloud.points.empty()) fail("empty point cloud (all " + std::to_string(points) + " points are NaN: no depth)");
  if (no_depth > 0 || height > 1)
    log::info(path, ": ", cloud.points.size(), " of ", points, " points (", width, " x ", height, ") have depth, ",
              no_depth, " are NaN and dropped");
  cloud.comment = text::join_lines(comments);
  if (have[7] && !is_default_viewpoint(vp_t, vp_q)) {
    cloud.has_viewpoint = true;
    cloud.viewpoint_position = vp_t;
    cloud.viewpoint_orientation = vp_q;
  } else {
    // PCL's convention: the default VIEWPOINT (or none, as in old VERSION .5 files) is the sensor at
    // the cloud's origin, looking along +z.
    log::info(path, have[7] ? ": VIEWPOINT is PCL's default (0 0 0 1 0 0 0)" : ": no VIEWPOINT in the header",
              ": taking the sensor to be at the cloud's origin");
    cloud.has_viewpoint = true;
    cloud.viewpoint_position = Eigen::Vector3d::Zero();
    cloud.viewpoint_orientation = Eigen::Quaterniond::Identity();
  }
  validate_point_cloud(path, cloud);
  return cloud;
}

}  // namespace detail

void write_pcd(const std::string& path, const PointCloud& cloud, bool binary, bool force) {
  write_pcd(path, cloud, binary ? PcdData::kBinary : PcdData::kAscii, force);
}

void write_pcd(const std::string& path, const PointCloud& cloud, PcdData data, bool force) {
  validate_point_cloud(path, cloud);
  check_output_writable(path, force);
  const bool rgb = cloud.has_colors(), nrm = cloud.has_normals();
  const std::size_t n = cloud.size();
  if (n > std::numeric_limits<std::uint32_t>::max() / 28)
    throw InputError(path, "too many points for a PCD file (" + std::to_string(n) + ")");

  // The cloud as PCL's blob: x y z [rgb] [normal_x normal_y normal_z], packed float32 (rgb is the
  // 0x00RRGGBB word: a float in binary files as PCL's PointXYZRGB, an unsigned integer in ascii
  // files as PCL writes it there).
  pcl::PCLPointCloud2 blob;
  std::vector<std::string> names = {"x", "y", "z"};
  if (rgb) names.push_back("rgb");
  if (nrm) names.insert(names.end(), {"normal_x", "normal_y", "normal_z"});
  for (std::size_t k = 0; k < names.size(); ++k) {
    pcl::PCLPointField f;
    f.name = names[k];
    f.offset = static_cast<std::uint32_t>(4 * k);
    f.datatype = (names[k] == "rgb" && data == PcdData::kAscii) ? pcl::PCLPointField::UINT32
                                                                : pcl::PCLPointField::FLOAT32;
    f.count = 1;
    blob.fields.push_back(f);
  }
  blob.width = static_cast<std::uint32_t>(n);
  blob.height = 1;
  blob.is_dense = true;
  blob.point_step = static_cast<std::uint32_t>(4 * names.size());
  blob.row_step = blob.point_step * blob.width;
  blob.data.resize(static_cast<std::size_t>(blob.row_step));
  {
    unsigned char* d = blob.data.data();
    auto put = [&](float v) {
      std::memcpy(d, &v, 4);
      d += 4;
    };
    for (std::size_t i = 0; i < n; ++i) {
      const auto& p = cloud.points[i];
      put(p.x());
      put(p.y());
      put(p.z());
      if (rgb) put(rgb_to_float(cloud.colors[i]));
      if (nrm) {
        put(cloud.normals[i].x());
        put(cloud.normals[i].y());
        put(cloud.normals[i].z());
      }
    }
  }
  Eigen::Vector4f origin = Eigen::Vector4f::Zero();
  Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  if (cloud.has_viewpoint) {
    origin.head<3>() = cloud.viewpoint_position.cast<float>();
    orientation = cloud.viewpoint_orientation.normalized().cast<float>();
  }

  pcl::PCDWriter writer;
  std::string out;
  if (data == PcdData::kBinaryCompressed) {
    std::ostringstream os;
    if (writer.writeBinaryCompressed(os, blob, origin, orientation) != 0)
      throw RuntimeFailure(path + ": PCL could not compress the cloud");
    out = os.str();
  } else if (data == PcdData::kBinary) {
    out = writer.generateHeaderBinary(blob, origin, orientation) + "DATA binary\n";  // PCL's writeBinary adds it
    out.append(reinterpret_cast<const char*>(blob.data.data()), blob.data.size());
  } else {
    out = writer.generateHeaderASCII(blob, origin, orientation) + "DATA ascii\n";
    out.reserve(out.size() + n * 12 * names.size());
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
  // robus's part of the header: the comment lines after PCL's banner, the viewpoint in exact
  // decimals (PCL states it in float precision).
  const std::size_t banner = out.find('\n');
  const std::size_t vp = out.find("\nVIEWPOINT ");
  const std::size_t body = out.find("\nDATA ");
  if (banner == std::string::npos || vp == std::string::npos || body == std::string::npos || vp > body)
    throw RuntimeFailure(path + ": unexpected PCD header from PCL");
  const std::size_t vp_end = out.find('\n', vp + 1);
  out.replace(vp + 1, vp_end - (vp + 1), "VIEWPOINT " + detail::viewpoint_numbers(cloud));
  std::string comments;
  for (const auto& line : text::split_lines(cloud.comment)) comments += line.empty() ? "#\n" : "# " + line + "\n";
  out.insert(banner + 1, comments);
  detail::write_cloud_bytes(path, out, force);
}

}  // namespace robus::io
