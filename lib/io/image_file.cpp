#include "io/image_file.h"

#include <zlib.h>

#include <Eigen/LU>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "core/whole_file.h"

namespace robus::io {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Whitespace-separated finite numbers; InputError when a token is not a number.
std::vector<double> parse_numbers(const std::string& path, const std::string& key, const std::string& text) {
  std::vector<double> out;
  std::istringstream is(text);
  std::string token;
  while (is >> token) {
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0' || !std::isfinite(v))
      throw InputError(path, key + ": '" + token + "' is not a finite number");
    out.push_back(v);
  }
  return out;
}

// Deflate cannot compress better than about 1032:1, so a stream of `size` bytes that would have to
// expand to much more is refused before anything is allocated for it (a few bytes declaring a
// huge image must not make the reader allocate gigabytes).
constexpr std::size_t kMaxDeflateRatio = 1032;

// The largest size along one axis robus reads (voxels).
constexpr int kMaxAxisSize = 1 << 20;

// Inflates a zlib or gzip stream to exactly `expected` bytes after discarding its first `skip`
// decompressed bytes (NRRD's byte skip of gzip data).
std::vector<std::uint8_t> inflate_all(const std::string& path, const char* data, std::size_t size,
                                      std::size_t expected, std::size_t skip = 0) {
  const std::size_t total = expected + skip;
  if (total / kMaxDeflateRatio > size + 64)
    throw InputError(path, "compressed data of " + std::to_string(size) + " bytes cannot hold the " +
                               std::to_string(total) + " bytes the header declares (truncated or corrupt)");
  std::vector<std::uint8_t> out(expected);
  std::vector<std::uint8_t> discard(std::min<std::size_t>(skip, 1 << 16));
  z_stream zs{};
  // 32 + MAX_WBITS: accept both zlib (MetaImage) and gzip (NRRD) streams.
  if (inflateInit2(&zs, 32 + MAX_WBITS) != Z_OK) throw RuntimeFailure("zlib initialisation failed");
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data));
  zs.avail_in = static_cast<uInt>(std::min<std::size_t>(size, std::numeric_limits<uInt>::max()));
  int rc = Z_OK;
  for (std::size_t left = skip; left > 0 && rc == Z_OK;) {
    const std::size_t n = std::min(left, discard.size());
    zs.next_out = discard.data();
    zs.avail_out = static_cast<uInt>(n);
    rc = inflate(&zs, Z_NO_FLUSH);
    left -= n - zs.avail_out;
    if (rc == Z_BUF_ERROR && zs.avail_out == n) break;  // no progress: the input ran out
  }
  std::size_t produced = 0;
  if (rc == Z_OK) {
    zs.next_out = out.data();
    zs.avail_out = static_cast<uInt>(expected);
    rc = inflate(&zs, Z_FINISH);
    produced = expected - zs.avail_out;
  }
  inflateEnd(&zs);
  if (rc == Z_STREAM_END && produced != expected)
    throw InputError(path, "compressed data is corrupt or truncated (" + std::to_string(produced) + " of " +
                               std::to_string(expected) + " bytes the header declares)");
  if (rc != Z_STREAM_END) {
    if (rc == Z_BUF_ERROR && zs.avail_out == 0)
      throw InputError(path, "compressed data holds more than the " + std::to_string(expected) +
                                 " bytes the header declares");
    throw InputError(path, "compressed data is corrupt or truncated (" + std::to_string(produced) + " of " +
                               std::to_string(expected) + " bytes decoded)");
  }
  return out;
}

std::string deflate_all(const std::vector<std::uint8_t>& data, bool gzip) {
  z_stream zs{};
  if (deflateInit2(&zs, 6, Z_DEFLATED, gzip ? 16 + MAX_WBITS : MAX_WBITS, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw RuntimeFailure("zlib initialisation failed");
  std::string out(deflateBound(&zs, static_cast<uLong>(data.size())) + 64, '\0');
  zs.next_in = const_cast<Bytef*>(data.data());
  zs.avail_in = static_cast<uInt>(data.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&zs, Z_FINISH);
  const std::size_t n = out.size() - zs.avail_out;
  deflateEnd(&zs);
  if (rc != Z_STREAM_END) throw RuntimeFailure("zlib compression failed");
  out.resize(n);
  return out;
}

std::string fmt(double v) {
  std::ostringstream os;
  os << std::setprecision(12) << v;
  return os.str();
}

void check_size(const std::string& path, const ImageFile& im) {
  for (int k = 0; k < 3; ++k)
    if (im.size[k] <= 0 || im.size[k] > kMaxAxisSize)
      throw InputError(path, "image size " + std::to_string(im.size[k]) + " along axis " + std::to_string(k) +
                                 " is not usable");
  const double n = static_cast<double>(im.size[0]) * im.size[1] * im.size[2];
  if (n > 4.0e9) throw InputError(path, "image of " + fmt(n) + " voxels is too large");
}

// Where the data block of a file begins: `offset` bytes in (after the header, or a header size to
// skip), or, with `at_end`, the last `expected` bytes of the file (MetaImage `HeaderSize = -1`,
// NRRD `byte skip: -1`; raw data only, as both formats define it).
struct DataPlacement {
  std::size_t offset = 0;
  bool at_end = false;
};

// The data block of `bytes` placed as above; `compressed` inflates it to `expected` bytes.
std::vector<std::uint8_t> read_data(const std::string& path, const std::string& bytes, DataPlacement where,
                                    bool compressed, std::size_t expected) {
  if (where.at_end) {
    if (compressed) throw InputError(path, "data at the end of the file (skip -1) needs raw, uncompressed data");
    if (bytes.size() < where.offset + expected)
      throw InputError(path, "data is truncated: " + std::to_string(bytes.size() - std::min(bytes.size(), where.offset)) +
                                 " of " + std::to_string(expected) + " bytes present");
    const char* p = bytes.data() + bytes.size() - expected;
    return std::vector<std::uint8_t>(p, p + expected);
  }
  if (where.offset > bytes.size()) throw InputError(path, "file ends before its data");
  const char* p = bytes.data() + where.offset;
  const std::size_t n = bytes.size() - where.offset;
  if (compressed) return inflate_all(path, p, n, expected);
  if (n < expected)
    throw InputError(path, "data is truncated: " + std::to_string(n) + " of " + std::to_string(expected) +
                               " bytes present");
  return std::vector<std::uint8_t>(p, p + expected);
}

// A header's byte or line count to skip: a non-negative integer, or -1 when `allow_end` (the
// data are the last bytes of the file). InputError naming the field otherwise.
long long parse_skip(const std::string& path, const std::string& key, const std::string& value, bool allow_end) {
  const auto v = parse_numbers(path, key, value);
  if (v.size() != 1 || v[0] != std::floor(v[0]) || v[0] < (allow_end ? -1 : 0) || v[0] > 4.0e9)
    throw InputError(path, key + " '" + value + "' is not " +
                               (allow_end ? "a byte count (or -1: data at the end of the file)" : "a count"));
  return static_cast<long long>(v[0]);
}

// The voxels a MetaImage header points at: after the header (ElementDataFile = LOCAL, where
// HeaderSize may only be 0 or -1) or in a data file named relative to the header's directory,
// HeaderSize bytes in (-1: its last bytes). LIST and file patterns (several data files, one per
// slice) are refused with InputError, as is a data file that is not a regular file (a device such
// as /dev/zero would never end).
std::vector<std::uint8_t> read_metaimage_data(const std::string& path, const std::string& bytes, std::size_t header_end,
                                              const std::string& data_file, long long header_size, bool compressed,
                                              std::size_t expected) {
  const std::string list = lower(data_file.substr(0, 4));
  if (list == "list" && (data_file.size() == 4 || std::isspace(static_cast<unsigned char>(data_file[4]))))
    throw InputError(path, "ElementDataFile = LIST (one data file per slice) is not supported; "
                           "write the image as one .mha (ElementDataFile = LOCAL) or one .raw file");
  if (data_file.find('%') != std::string::npos)
    throw InputError(path, "ElementDataFile '" + data_file + "' is a file pattern (one file per slice), "
                           "which is not supported; write the image as one .mha or one .raw file");
  if (data_file.empty()) throw InputError(path, "ElementDataFile is empty");
  DataPlacement where;
  where.at_end = header_size < 0;
  if (data_file == "LOCAL") {
    if (header_size > 0)
      throw InputError(path, "HeaderSize " + std::to_string(header_size) +
                                 " with ElementDataFile = LOCAL is not supported (only 0, or -1: data at the end)");
    where.offset = header_end;
    return read_data(path, bytes, where, compressed, expected);
  }
  if (header_size > 0) where.offset = static_cast<std::size_t>(header_size);
  const auto raw = (std::filesystem::path(path).parent_path() / data_file).string();
  std::error_code ec;
  const auto kind = std::filesystem::status(raw, ec).type();
  if (kind != std::filesystem::file_type::not_found && kind != std::filesystem::file_type::regular &&
      kind != std::filesystem::file_type::directory)
    throw InputError(path, "ElementDataFile " + raw + " is not a regular file");
  return read_data(raw, read_whole_file(raw), where, compressed, expected);
}

ImageFile read_metaimage(const std::string& path, const std::string& bytes) {
  ImageFile im;
  std::size_t pos = 0;
  bool compressed = false, have_dims = false, have_type = false, found_data = false;
  int ndims = 0, channels = 1;
  long long header_size = 0;  // HeaderSize: bytes before the data in the data file; -1 = at its end
  std::string data_file;
  while (pos < bytes.size()) {
    const auto eol = bytes.find('\n', pos);
    const std::string line = bytes.substr(pos, eol == std::string::npos ? std::string::npos : eol - pos);
    pos = eol == std::string::npos ? bytes.size() : eol + 1;
    const std::string t = trim(line);
    if (t.empty()) continue;
    const auto eq = t.find('=');
    if (eq == std::string::npos) throw InputError(path, "header line '" + t.substr(0, 60) + "' has no '='");
    const std::string key = trim(t.substr(0, eq));
    const std::string value = trim(t.substr(eq + 1));
    if (key == "HeaderSize") {
      header_size = parse_skip(path, key, value, true);
      continue;
    }
    if (key == "ObjectType" || key == "BinaryData" || key == "BinaryDataByteOrderMSB" ||
        key == "CompressedDataSize" || key == "CenterOfRotation") {
      if (key == "ObjectType" && value != "Image") throw InputError(path, "ObjectType is '" + value + "', expected Image");
      if (key == "BinaryData" && lower(value) != "true") throw InputError(path, "ASCII MetaImage data is not supported");
      continue;
    }
    if (key == "NDims") {
      const auto v = parse_numbers(path, key, value);
      if (v.size() != 1 || (v[0] != 2 && v[0] != 3)) throw InputError(path, "NDims must be 2 or 3, found '" + value + "'");
      ndims = static_cast<int>(v[0]);
    } else if (key == "DimSize") {
      const auto v = parse_numbers(path, key, value);
      if (v.size() < 2 || v.size() > 3) throw InputError(path, "DimSize needs 2 or 3 values, found '" + value + "'");
      for (std::size_t k = 0; k < v.size(); ++k) {
        // Bounded before the cast to int (a larger double does not convert: undefined behaviour).
        if (v[k] != std::floor(v[k]) || v[k] < 1 || v[k] > kMaxAxisSize)
          throw InputError(path, "DimSize '" + value + "' is not a list of positive sizes up to " + std::to_string(kMaxAxisSize));
        im.size[k] = static_cast<int>(v[k]);
      }
      if (v.size() == 2) im.size[2] = 1;
      have_dims = true;
    } else if (key == "ElementSpacing" || key == "ElementSize") {
      const auto v = parse_numbers(path, key, value);
      if (v.size() < 2) throw InputError(path, key + " needs 2 or 3 values");
      for (std::size_t k = 0; k < v.size() && k < 3; ++k) {
        if (!(v[k] > 0)) throw InputError(path, key + " must be positive, found '" + value + "'");
        if (key == "ElementSpacing") im.spacing[static_cast<int>(k)] = v[k];
      }
    } else if (key == "Offset" || key == "Position" || key == "Origin") {
      const auto v = parse_numbers(path, key, value);
      if (v.size() < 2) throw InputError(path, key + " needs 2 or 3 values");
      for (std::size_t k = 0; k < v.size() && k < 3; ++k) im.origin[static_cast<int>(k)] = v[k];
    } else if (key == "TransformMatrix" || key == "Rotation" || key == "Orientation") {
      const auto v = parse_numbers(path, key, value);
      if (v.size() == 9) {
        for (int a = 0; a < 3; ++a)
          for (int r = 0; r < 3; ++r) im.direction(r, a) = v[static_cast<std::size_t>(a * 3 + r)];
      } else if (v.size() == 4) {
        im.direction.setIdentity();
        for (int a = 0; a < 2; ++a)
          for (int r = 0; r < 2; ++r) im.direction(r, a) = v[static_cast<std::size_t>(a * 2 + r)];
      } else {
        throw InputError(path, key + " needs 4 or 9 values");
      }
    } else if (key == "ElementType") {
      // MET_CHAR is signed: read as unsigned its negative values would turn into bright ones.
      if (value == "MET_CHAR")
        throw InputError(path, "ElementType MET_CHAR (signed 8-bit) is not supported: robus reads unsigned 8-bit "
                               "images (MET_UCHAR); convert the image first");
      if (value != "MET_UCHAR")
        throw InputError(path, "ElementType " + value + " is not supported (robus reads 8-bit images: MET_UCHAR)");
      have_type = true;
    } else if (key == "ElementNumberOfChannels") {
      const auto v = parse_numbers(path, key, value);
      if (v.size() != 1 || v[0] != 1) throw InputError(path, "ElementNumberOfChannels " + value + " is not supported (grey images only)");
      channels = 1;
    } else if (key == "CompressedData") {
      compressed = lower(value) == "true";
    } else if (key == "ElementDataFile") {
      data_file = value;
      found_data = true;
      break;
    } else {
      im.fields.emplace_back(key, value);
    }
  }
  (void)channels;
  if (ndims == 0 && !have_dims) throw InputError(path, "not a MetaImage file (no NDims/DimSize header)");
  if (!have_dims) throw InputError(path, "header has no DimSize");
  if (!have_type) throw InputError(path, "header has no ElementType");
  if (!found_data) throw InputError(path, "header has no ElementDataFile (truncated header?)");
  check_size(path, im);
  const std::size_t expected = im.voxel_count();
  im.voxels = read_metaimage_data(path, bytes, pos, data_file, header_size, compressed, expected);
  if (!im.direction.allFinite() || std::abs(im.direction.determinant()) < 1e-6)
    throw InputError(path, "TransformMatrix is singular");
  return im;
}

// "(a,b,c)" vectors or "none" tokens of an NRRD `space directions` / `space origin` field.
std::vector<std::vector<double>> parse_nrrd_vectors(const std::string& path, const std::string& key,
                                                    const std::string& value) {
  std::vector<std::vector<double>> out;
  std::size_t i = 0;
  while (i < value.size()) {
    if (std::isspace(static_cast<unsigned char>(value[i]))) { ++i; continue; }
    if (value.compare(i, 4, "none") == 0) { out.emplace_back(); i += 4; continue; }
    if (value[i] != '(') throw InputError(path, key + ": expected '(' in '" + value + "'");
    const auto close = value.find(')', i);
    if (close == std::string::npos) throw InputError(path, key + ": unbalanced '(' in '" + value + "'");
    std::string inner = value.substr(i + 1, close - i - 1);
    for (auto& c : inner) if (c == ',') c = ' ';
    out.push_back(parse_numbers(path, key, inner));
    i = close + 1;
  }
  return out;
}

// The voxels of an attached-data NRRD whose header ends at `header_end`: `line_skip` lines are
// skipped first (in the file as stored), then `byte_skip` bytes -- of the decompressed data for
// gzip, as the NRRD format defines it; -1 (raw only) means the data are the file's last bytes.
std::vector<std::uint8_t> read_nrrd_data(const std::string& path, const std::string& bytes, std::size_t header_end,
                                         long long line_skip, long long byte_skip, bool compressed, std::size_t expected) {
  std::size_t start = header_end;
  for (long long k = 0; k < line_skip; ++k) {
    const auto eol = bytes.find('\n', start);
    if (eol == std::string::npos)
      throw InputError(path, "line skip " + std::to_string(line_skip) + ": the file ends after " + std::to_string(k) +
                                 " lines of its data");
    start = eol + 1;
  }
  DataPlacement where;
  where.offset = start;
  if (byte_skip < 0) {
    if (compressed) throw InputError(path, "byte skip -1 (data at the end) needs raw encoding, not gzip");
    where.at_end = true;
    return read_data(path, bytes, where, false, expected);
  }
  if (!compressed) {
    where.offset += static_cast<std::size_t>(byte_skip);
    return read_data(path, bytes, where, false, expected);
  }
  if (where.offset > bytes.size()) throw InputError(path, "file ends before its data");
  return inflate_all(path, bytes.data() + where.offset, bytes.size() - where.offset, expected,
                     static_cast<std::size_t>(byte_skip));
}

ImageFile read_nrrd(const std::string& path, const std::string& bytes) {
  ImageFile im;
  std::size_t pos = bytes.find('\n');
  if (pos == std::string::npos) throw InputError(path, "NRRD header is truncated");
  ++pos;
  int dimension = 0;
  bool have_sizes = false, have_type = false, compressed = false, header_done = false;
  std::vector<std::vector<double>> directions;
  std::vector<double> spacings;
  long long line_skip = 0, byte_skip = 0;  // NRRD "line skip" / "byte skip" (-1: data at the end)
  while (pos < bytes.size()) {
    const auto eol = bytes.find('\n', pos);
    if (eol == std::string::npos) break;
    std::string line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) { header_done = true; break; }
    if (line[0] == '#') continue;
    const auto kv = line.find(":=");
    const auto colon = line.find(": ");
    if (kv != std::string::npos && (colon == std::string::npos || kv < colon)) {
      im.fields.emplace_back(trim(line.substr(0, kv)), trim(line.substr(kv + 2)));
      continue;
    }
    if (colon == std::string::npos) throw InputError(path, "NRRD header line '" + line.substr(0, 60) + "' is malformed");
    const std::string key = lower(trim(line.substr(0, colon)));
    const std::string value = trim(line.substr(colon + 2));
    if (key == "dimension") {
      const auto v = parse_numbers(path, key, value);
      if (v.size() != 1 || (v[0] != 2 && v[0] != 3)) throw InputError(path, "dimension must be 2 or 3, found '" + value + "'");
      dimension = static_cast<int>(v[0]);
    } else if (key == "sizes") {
      const auto v = parse_numbers(path, key, value);
      if (v.size() < 2 || v.size() > 3) throw InputError(path, "sizes needs 2 or 3 values");
      for (std::size_t k = 0; k < v.size(); ++k) {
        if (v[k] != std::floor(v[k]) || v[k] < 1 || v[k] > kMaxAxisSize)
          throw InputError(path, "sizes '" + value + "' is not a list of positive sizes up to " + std::to_string(kMaxAxisSize));
        im.size[k] = static_cast<int>(v[k]);
      }
      if (v.size() == 2) im.size[2] = 1;
      have_sizes = true;
    } else if (key == "type") {
      const std::string t = lower(value);
      if (t == "signed char" || t == "int8" || t == "int8_t")
        throw InputError(path, "type '" + value + "' (signed 8-bit) is not supported: robus reads unsigned 8-bit "
                               "images (uchar); convert the image first");
      if (t != "uchar" && t != "unsigned char" && t != "uint8" && t != "uint8_t")
        throw InputError(path, "type '" + value + "' is not supported (robus reads 8-bit images: uchar)");
      have_type = true;
    } else if (key == "encoding") {
      const std::string e = lower(value);
      if (e == "gzip" || e == "gz") compressed = true;
      else if (e != "raw") throw InputError(path, "encoding '" + value + "' is not supported (raw or gzip)");
    } else if (key == "space directions") {
      directions = parse_nrrd_vectors(path, key, value);
    } else if (key == "space origin") {
      const auto v = parse_nrrd_vectors(path, key, value);
      if (v.size() != 1 || v[0].size() < 2) throw InputError(path, "space origin '" + value + "' is malformed");
      for (std::size_t k = 0; k < v[0].size() && k < 3; ++k) im.origin[static_cast<int>(k)] = v[0][k];
    } else if (key == "spacings") {
      std::istringstream is(value);
      std::string tok;
      while (is >> tok) spacings.push_back(tok == "nan" ? 1.0 : std::strtod(tok.c_str(), nullptr));
    } else if (key == "kinds") {
      im.fields.emplace_back("Kinds", value);
    } else if (key == "line skip" || key == "lineskip") {
      line_skip = parse_skip(path, key, value, false);
    } else if (key == "byte skip" || key == "byteskip") {
      byte_skip = parse_skip(path, key, value, true);
    } else if (key == "data file" || key == "datafile") {
      throw InputError(path, "detached NRRD data ('data file') is not supported; use an attached .nrrd");
    } else if (key == "space" || key == "endian" || key == "space dimension" || key == "content") {
      if (key == "space") im.fields.emplace_back("NrrdSpace", value);
    } else {
      // other standard fields (thicknesses, labels, units...) carry nothing robus needs
    }
  }
  if (!header_done) throw InputError(path, "NRRD header is truncated (no blank line before the data)");
  if (dimension == 0 || !have_sizes) throw InputError(path, "NRRD header lacks dimension or sizes");
  if (!have_type) throw InputError(path, "NRRD header lacks type");
  int axis = 0;
  for (const auto& d : directions) {
    if (axis >= 3) break;
    if (d.empty()) { ++axis; continue; }
    if (d.size() < 2) throw InputError(path, "space directions vector is malformed");
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < d.size() && k < 3; ++k) v[static_cast<int>(k)] = d[k];
    const double n = v.norm();
    if (!(n > 0)) throw InputError(path, "space directions has a zero vector");
    im.spacing[axis] = n;
    im.direction.col(axis) = v / n;
    ++axis;
  }
  if (directions.empty())
    for (std::size_t k = 0; k < spacings.size() && k < 3; ++k)
      if (spacings[k] > 0) im.spacing[static_cast<int>(k)] = spacings[k];
  check_size(path, im);
  im.voxels = read_nrrd_data(path, bytes, pos, line_skip, byte_skip, compressed, im.voxel_count());
  if (std::abs(im.direction.determinant()) < 1e-6) throw InputError(path, "space directions are singular");
  return im;
}

}  // namespace

const std::string* ImageFile::field(const std::string& key) const {
  for (const auto& [k, v] : fields)
    if (k == key) return &v;
  return nullptr;
}

void ImageFile::set_field(const std::string& key, const std::string& value) {
  for (auto& [k, v] : fields)
    if (k == key) { v = value; return; }
  fields.emplace_back(key, value);
}

bool image_format_from_path(const std::string& path, ImageFormat* format) {
  const std::string ext = file_extension(path);
  if (ext == "mha" || ext == "mhd") { *format = ImageFormat::kMetaImage; return true; }
  if (ext == "nrrd") { *format = ImageFormat::kNrrd; return true; }
  return false;
}

ImageFormat image_output_format(const std::string& path) {
  ImageFormat format;
  if (!image_format_from_path(path, &format)) throw UsageError(path + ": output must end in .mha or .nrrd");
  return format;
}

ImageFile read_image_file(const std::string& path) { return read_image_bytes(read_whole_file(path), path); }

ImageFile read_image_bytes(const std::string& bytes, const std::string& path) {
  if (bytes.empty()) throw InputError(path, "empty file");
  if (bytes.compare(0, 4, "NRRD") == 0) return read_nrrd(path, bytes);
  const auto probe = bytes.substr(0, std::min<std::size_t>(bytes.size(), 4096));
  if (probe.find("NDims") == std::string::npos && probe.find("ObjectType") == std::string::npos)
    throw InputError(path, "not a MetaImage or NRRD file");
  return read_metaimage(path, bytes);
}

void write_image_file_direct(const std::string& path, ImageFormat format, const ImageFile& im, bool compress) {
  if (im.voxels.size() != im.voxel_count()) throw RuntimeFailure(path + ": image data size does not match its dimensions");
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw RuntimeFailure(path + ": cannot open for writing");
  const std::string payload = compress ? deflate_all(im.voxels, format == ImageFormat::kNrrd)
                                       : std::string(im.voxels.begin(), im.voxels.end());
  const std::string* kinds = im.field("Kinds");
  const bool is_sequence = kinds && kinds->find("list") != std::string::npos;
  std::ostringstream h;
  if (format == ImageFormat::kMetaImage) {
    const std::string* orient = im.field("AnatomicalOrientation");
    h << "ObjectType = Image\nNDims = 3\n";
    h << "AnatomicalOrientation = " << (orient ? *orient : std::string("RAI")) << "\n";
    h << "BinaryData = True\nBinaryDataByteOrderMSB = False\nCenterOfRotation = 0 0 0\n";
    h << "CompressedData = " << (compress ? "True" : "False") << "\n";
    if (compress) h << "CompressedDataSize = " << payload.size() << "\n";
    h << "DimSize = " << im.size[0] << " " << im.size[1] << " " << im.size[2] << "\n";
    h << "ElementSpacing = " << fmt(im.spacing[0]) << " " << fmt(im.spacing[1]) << " " << fmt(im.spacing[2]) << "\n";
    h << "ElementType = MET_UCHAR\n";
    h << "Offset = " << fmt(im.origin[0]) << " " << fmt(im.origin[1]) << " " << fmt(im.origin[2]) << "\n";
    h << "TransformMatrix =";
    for (int a = 0; a < 3; ++a)
      for (int r = 0; r < 3; ++r) h << " " << fmt(im.direction(r, a));
    h << "\n";
    for (const auto& [k, v] : im.fields)
      if (k != "AnatomicalOrientation" && k != "NrrdSpace") h << k << " = " << v << "\n";
    h << "ElementDataFile = LOCAL\n";
  } else {
    h << "NRRD0004\n# written by robus\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\n";
    h << "sizes: " << im.size[0] << " " << im.size[1] << " " << im.size[2] << "\n";
    h << "space directions:";
    for (int a = 0; a < 3; ++a) {
      if (a == 2 && is_sequence) { h << " none"; continue; }
      const Eigen::Vector3d v = im.direction.col(a) * im.spacing[a];
      h << " (" << fmt(v[0]) << "," << fmt(v[1]) << "," << fmt(v[2]) << ")";
    }
    h << "\n";
    h << "kinds: " << (kinds ? *kinds : std::string("domain domain domain")) << "\n";
    h << "endian: little\nencoding: " << (compress ? "gzip" : "raw") << "\n";
    h << "space origin: (" << fmt(im.origin[0]) << "," << fmt(im.origin[1]) << "," << fmt(im.origin[2]) << ")\n";
    for (const auto& [k, v] : im.fields)
      if (k != "Kinds" && k != "NrrdSpace" && k != "AnatomicalOrientation") h << k << ":=" << v << "\n";
    h << "\n";
  }
  const std::string header = h.str();
  f.write(header.data(), static_cast<std::streamsize>(header.size()));
  f.write(payload.data(), static_cast<std::streamsize>(payload.size()));
  if (!f) throw RuntimeFailure(path + ": write failed");
}

void write_image_file(const std::string& path, const ImageFile& image, bool force, bool compress) {
  const ImageFormat format = image_output_format(path);
  AtomicOutput out(path, force);
  write_image_file_direct(out.temp_path(), format, image, compress);
  out.commit();
}

}  // namespace robus::io
