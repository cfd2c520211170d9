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
  std::vector<hsize_t> maxdims = shape;
  maxdims[0] = H5S_UNLIMITED;
  H5::DataSpace space(static_cast<int>(shape.size()), shape.data(), maxdims.data());
  H5::DSetCreatPropList props;
  std::vector<hsize_t> chunk = shape;
  chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(chunk_rows, std::max<hsize_t>(shape[0], 1)));
  for (std::size_t i = 1; i < chunk.size(); ++i) chunk[i] = std::max<hsize_t>(1, chunk[i]);
  props.setChunk(static_cast<int>(chunk.size()), chunk.data());
  props.setShuffle();
  props.setDeflate(4);
  // No modification times in object headers: the same data gives byte-identical files.
  H5Pset_obj_track_times(props.getId(), false);
  H5::DataSet ds = g.createDataSet(name, type, space, props);
  if (count) ds.write(data, type);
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
  try {
    if (!ptrs.empty()) ds.read(ptrs.data(), type);
  } catch (const H5::Exception&) {
    throw InputError(file, where + ": strings cannot be read (fixed-length or corrupt)");
  }
  std::vector<std::string> out;
  out.reserve(ptrs.size());
  for (char* p : ptrs) out.emplace_back(p ? p : "");
  if (!ptrs.empty()) {
    H5::DataSpace space = ds.getSpace();
    H5Dvlen_reclaim(type.getId(), space.getId(), H5P_DEFAULT, ptrs.data());
  }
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
