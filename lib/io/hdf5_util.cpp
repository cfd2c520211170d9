#include "io/hdf5_util.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/errors.h"

namespace robus::io::h5 {

H5::H5File open_read(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path, "no such file");
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, "is a directory");
  {
    // HDF5 files start with this 8-byte signature (at offset 0 unless a user block is used).
    static const unsigned char kSig[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
    std::ifstream f(path, std::ios::binary);
    unsigned char head[8] = {0};
    f.read(reinterpret_cast<char*>(head), 8);
    if (f.gcount() < 8 || std::memcmp(head, kSig, 8) != 0) {
      if (H5::H5File::isHdf5(path) <= 0) throw InputError(path, "not an HDF5 file");
    }
  }
  try {
    return H5::H5File(path, H5F_ACC_RDONLY);
  } catch (const H5::Exception&) {
    throw InputError(path, "HDF5 file cannot be opened (truncated or corrupt)");
  }
}

H5::Group create_group(H5::Group& parent, const std::string& name) {
  hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
  H5Pset_obj_track_times(gcpl, false);
  hid_t id = H5Gcreate2(parent.getId(), name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT);
  H5Pclose(gcpl);
  if (id < 0) throw H5::GroupIException("create_group", "cannot create group " + name);
  H5::Group g(id);
  H5Gclose(id);  // H5::Group(id) took its own reference
  return g;
}

bool exists(const H5::Group& parent, const std::string& name) {
  // Walk the path one link at a time: H5Lexists fails on missing intermediate groups.
  std::string sofar;
  std::size_t pos = 0;
  while (pos <= name.size()) {
    std::size_t next = name.find('/', pos);
    if (next == std::string::npos) next = name.size();
    sofar += (sofar.empty() ? "" : "/") + name.substr(pos, next - pos);
    if (H5Lexists(parent.getId(), sofar.c_str(), H5P_DEFAULT) <= 0) return false;
    pos = next + 1;
  }
  return true;
}

namespace {

template <typename T>
void write_nd(H5::Group& g, const std::string& name, const T* data, std::size_t count,
              const std::vector<hsize_t>& shape, hsize_t chunk_rows, const H5::PredType& type) {
  hsize_t total = 1;
  for (hsize_t d : shape) total *= d;
  if (total != count) throw std::logic_error("write " + name + ": data size does not match shape");
  const std::vector<hsize_t> row_shape(shape.begin() + 1, shape.end());
  RowAppender out(g, name, type, row_shape, std::min<hsize_t>(chunk_rows, std::max<hsize_t>(shape[0], 1)),
                  /*deflate_level=*/4, /*shuffle=*/true);
  out.append(data, shape[0]);
  out.flush();
}

}  // namespace

void write_f64(H5::Group& g, const std::string& name, const std::vector<double>& data,
               const std::vector<hsize_t>& shape, hsize_t chunk_rows) {
  write_nd(g, name, data.data(), data.size(), shape, chunk_rows, H5::PredType::NATIVE_DOUBLE);
}

void write_u8(H5::Group& g, const std::string& name, const std::vector<std::uint8_t>& data,
              const std::vector<hsize_t>& shape, hsize_t chunk_rows) {
  write_nd(g, name, data.data(), data.size(), shape, chunk_rows, H5::PredType::NATIVE_UINT8);
}

RowAppender::RowAppender(H5::Group& g, const std::string& name, const H5::PredType& type,
                         std::vector<hsize_t> row_shape, hsize_t chunk_rows, int deflate_level, bool shuffle)
    : type_(type), row_shape_(std::move(row_shape)), chunk_rows_(std::max<hsize_t>(1, chunk_rows)) {
  std::vector<hsize_t> dims{0}, maxdims{H5S_UNLIMITED}, chunk{chunk_rows_};
  std::size_t row_elements = 1;
  for (hsize_t d : row_shape_) {
    dims.push_back(d);
    maxdims.push_back(d);
    chunk.push_back(std::max<hsize_t>(1, d));
    row_elements *= static_cast<std::size_t>(d);
  }
  row_bytes_ = row_elements * type.getSize();
  H5::DataSpace space(static_cast<int>(dims.size()), dims.data(), maxdims.data());
  H5::DSetCreatPropList props;
  props.setChunk(static_cast<int>(chunk.size()), chunk.data());
  if (shuffle) props.setShuffle();
  if (deflate_level > 0) props.setDeflate(deflate_level);
  // No modification times in object headers: the same data gives byte-identical files.
  H5Pset_obj_track_times(props.getId(), false);
  ds_ = g.createDataSet(name, type, space, props);
}

void RowAppender::append(const void* rows, hsize_t n) {
  const auto* p = static_cast<const unsigned char*>(rows);
  // Whole chunks straight from the caller's memory when nothing is buffered (frames, whole arrays).
  if (buffered_ == 0 && n >= chunk_rows_) {
    const hsize_t whole = n - n % chunk_rows_;
    write_block(p, whole);
    p += whole * row_bytes_;
    n -= whole;
  }
  while (n > 0) {
    const hsize_t take = std::min(n, chunk_rows_ - buffered_);
    buffer_.insert(buffer_.end(), p, p + take * row_bytes_);
    buffered_ += take;
    p += take * row_bytes_;
    n -= take;
    if (buffered_ == chunk_rows_) flush();
  }
}

void RowAppender::flush() {
  if (buffered_ == 0) return;
  const hsize_t n = buffered_;
  buffered_ = 0;
  write_block(buffer_.data(), n);
  buffer_.clear();
}

void RowAppender::append_compressed_row(const void* chunk, std::size_t bytes) {
  if (chunk_rows_ != 1) throw std::logic_error("append_compressed_row: the dataset holds more than one row per chunk");
  flush();
  std::vector<hsize_t> size{written_ + 1}, start{written_};
  for (hsize_t d : row_shape_) {
    size.push_back(d);
    start.push_back(0);
  }
  ds_.extend(size.data());
  if (H5Dwrite_chunk(ds_.getId(), H5P_DEFAULT, 0, start.data(), bytes, chunk) < 0)
    throw H5::DataSetIException("append_compressed_row", "H5Dwrite_chunk failed");
  ++written_;
}

void RowAppender::write_block(const void* rows, hsize_t n) {
  if (n == 0) return;
  std::vector<hsize_t> size{written_ + n}, start{written_}, count{n};
  for (hsize_t d : row_shape_) {
    size.push_back(d);
    start.push_back(0);
    count.push_back(d);
  }
  ds_.extend(size.data());
  H5::DataSpace file_space = ds_.getSpace();
  file_space.selectHyperslab(H5S_SELECT_SET, count.data(), start.data());
  H5::DataSpace memory_space(static_cast<int>(count.size()), count.data());
  ds_.write(rows, type_, memory_space, file_space);
  written_ += n;
}

void write_strings(H5::Group& g, const std::string& name, const std::vector<std::string>& data) {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);
  hsize_t dims[1] = {data.size()};
  H5::DataSpace space(1, dims);
  H5::DSetCreatPropList props;
  H5Pset_obj_track_times(props.getId(), false);
  H5::DataSet ds = g.createDataSet(name, type, space, props);
  std::vector<const char*> ptrs;
  ptrs.reserve(data.size());
  for (const auto& s : data) ptrs.push_back(s.c_str());
  if (!data.empty()) ds.write(ptrs.data(), type);
}

void write_string(H5::Group& g, const std::string& name, const std::string& text) {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);
  H5::DSetCreatPropList props;
  H5Pset_obj_track_times(props.getId(), false);
  H5::DataSet ds = g.createDataSet(name, type, H5::DataSpace(H5S_SCALAR), props);
  const char* p = text.c_str();
  ds.write(&p, type);
}

std::vector<hsize_t> shape_of(const H5::DataSet& ds) {
  H5::DataSpace space = ds.getSpace();
  const int rank = space.getSimpleExtentNdims();
  std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(rank, 0)));
  if (rank > 0) space.getSimpleExtentDims(dims.data());
  return dims;
}

std::string object_path(const H5::H5Location& loc) {
  ssize_t len = H5Iget_name(loc.getId(), nullptr, 0);
  if (len <= 0) return "?";
  std::string s(static_cast<std::size_t>(len) + 1, '\0');
  H5Iget_name(loc.getId(), s.data(), s.size());
  s.resize(static_cast<std::size_t>(len));
  return s;
}

namespace {

H5::DataSet open_dataset(const H5::Group& g, const std::string& name, const std::string& file) {
  const std::string where = object_path(g) + (object_path(g) == "/" ? "" : "/") + name;
  if (!exists(g, name)) throw InputError(file, where + ": missing");
  try {
    return g.openDataSet(name);
  } catch (const H5::Exception&) {
    throw InputError(file, where + ": not a dataset (or unreadable)");
  }
}

std::string ds_where(const H5::DataSet& ds) { return object_path(ds); }

template <typename T>
std::vector<T> read_nd(const H5::Group& g, const std::string& name, const std::string& file,
                       const std::vector<hsize_t>& trailing, std::vector<hsize_t>* shape_out,
                       H5T_class_t want_class, const H5::PredType& mem_type, const char* kind) {
  H5::DataSet ds = open_dataset(g, name, file);
  const std::string where = ds_where(ds);
  if (ds.getTypeClass() != want_class)
    throw InputError(file, where + ": expected " + kind + " data");
  std::vector<hsize_t> shape = shape_of(ds);
  if (!trailing.empty()) {
    if (shape.size() != trailing.size() + 1) {
      throw InputError(file, where + ": expected rank " + std::to_string(trailing.size() + 1) +
                                 ", found rank " + std::to_string(shape.size()));
    }
    for (std::size_t i = 0; i < trailing.size(); ++i) {
      if (trailing[i] != 0 && shape[i + 1] != trailing[i])
        throw InputError(file, where + ": dimension " + std::to_string(i + 1) + " is " +
                                   std::to_string(shape[i + 1]) + ", expected " +
                                   std::to_string(trailing[i]));
    }
  }
  hsize_t total = 1;
  for (hsize_t d : shape) total *= d;
  std::vector<T> out(total);
  try {
    if (total) ds.read(out.data(), mem_type);
  } catch (const H5::Exception&) {
    throw InputError(file, where + ": data cannot be read (truncated or corrupt file)");
  }
  if (shape_out) *shape_out = shape;
  return out;
}

}  // namespace

std::vector<double> read_f64(const H5::Group& g, const std::string& name, const std::string& file,
                             const std::vector<hsize_t>& trailing, std::vector<hsize_t>* shape) {
  return read_nd<double>(g, name, file, trailing, shape, H5T_FLOAT, H5::PredType::NATIVE_DOUBLE,
                         "floating-point");
}

std::vector<std::uint8_t> read_u8(const H5::Group& g, const std::string& name,
                                  const std::string& file, std::vector<hsize_t>* shape) {
  return read_nd<std::uint8_t>(g, name, file, {}, shape, H5T_INTEGER, H5::PredType::NATIVE_UINT8,
                               "integer");
}

std::vector<std::string> read_strings(const H5::Group& g, const std::string& name,
                                      const std::string& file) {
  H5::DataSet ds = open_dataset(g, name, file);
  const std::string where = ds_where(ds);
  if (ds.getTypeClass() != H5T_STRING) throw InputError(file, where + ": expected strings");
  std::vector<hsize_t> shape = shape_of(ds);
  if (shape.size() != 1) throw InputError(file, where + ": expected a 1-D list of strings");
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  std::vector<char*> ptrs(shape[0], nullptr);
  // HDF5 allocates each variable-length string; they are reclaimed on every way out, also when
  // the read fails partway (the strings read so far) or a copy below throws.
  struct Reclaim {
    const H5::StrType& type;
    const H5::DataSet& ds;
    std::vector<char*>& ptrs;
    ~Reclaim() {
      if (ptrs.empty()) return;
      try {
        H5::DataSpace space = ds.getSpace();
        H5Dvlen_reclaim(type.getId(), space.getId(), H5P_DEFAULT, ptrs.data());
      } catch (const H5::Exception&) {
        // Nothing more can be done from here; the data set opened a moment ago.
      }
    }
  } reclaim{type, ds, ptrs};
  try {
    if (!ptrs.empty()) ds.read(ptrs.data(), type);
  } catch (const H5::Exception&) {
    throw InputError(file, where + ": strings cannot be read (fixed-length or corrupt)");
  }
  std::vector<std::string> out;
  out.reserve(ptrs.size());
  for (char* p : ptrs) out.emplace_back(p ? p : "");
  return out;
}

std::string read_string(const H5::Group& g, const std::string& name, const std::string& file) {
  H5::DataSet ds = open_dataset(g, name, file);
  const std::string where = ds_where(ds);
  if (ds.getTypeClass() != H5T_STRING) throw InputError(file, where + ": expected a string");
  try {
    std::string s;
    ds.read(s, ds.getStrType());
    return s;
  } catch (const H5::Exception&) {
    throw InputError(file, where + ": string cannot be read");
  }
}

void set_attr(H5::H5Object& obj, const std::string& name, const std::string& value) {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);
  if (obj.attrExists(name)) obj.removeAttr(name);
  H5::Attribute a = obj.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
  const char* p = value.c_str();
  a.write(type, &p);
}

void set_attr(H5::H5Object& obj, const std::string& name, double value) {
  set_attr(obj, name, std::vector<double>{value});
}

void set_attr(H5::H5Object& obj, const std::string& name, const std::vector<double>& value) {
  if (obj.attrExists(name)) obj.removeAttr(name);
  hsize_t dims[1] = {value.size()};
  H5::Attribute a = obj.createAttribute(name, H5::PredType::NATIVE_DOUBLE, H5::DataSpace(1, dims));
  a.write(H5::PredType::NATIVE_DOUBLE, value.data());
}

bool has_attr(const H5::H5Object& obj, const std::string& name) { return obj.attrExists(name); }

std::string get_attr_string(const H5::H5Object& obj, const std::string& name,
                            const std::string& file, const std::string& where) {
  if (!obj.attrExists(name)) throw InputError(file, where + ": attribute '" + name + "' missing");
  try {
    H5::Attribute a = obj.openAttribute(name);
    if (a.getTypeClass() != H5T_STRING)
      throw InputError(file, where + ": attribute '" + name + "' is not a string");
    std::string s;
    a.read(a.getStrType(), s);
    return s;
  } catch (const H5::Exception&) {
    throw InputError(file, where + ": attribute '" + name + "' cannot be read");
  }
}

std::vector<double> get_attr_f64(const H5::H5Object& obj, const std::string& name,
                                 const std::string& file, const std::string& where) {
  if (!obj.attrExists(name)) throw InputError(file, where + ": attribute '" + name + "' missing");
  try {
    H5::Attribute a = obj.openAttribute(name);
    if (a.getTypeClass() != H5T_FLOAT && a.getTypeClass() != H5T_INTEGER)
      throw InputError(file, where + ": attribute '" + name + "' is not numeric");
    H5::DataSpace space = a.getSpace();
    const hssize_t n = space.getSimpleExtentNpoints();
    std::vector<double> v(static_cast<std::size_t>(std::max<hssize_t>(n, 0)));
    if (!v.empty()) a.read(H5::PredType::NATIVE_DOUBLE, v.data());
    return v;
  } catch (const H5::Exception&) {
    throw InputError(file, where + ": attribute '" + name + "' cannot be read");
  }
}

}  // namespace robus::io::h5
