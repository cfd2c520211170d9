#pragma once
// Small helpers over the HDF5 C++ API: typed N-d datasets with shape checks, string
// attributes, and opening files with messages that name the file and the object.
#include <H5Cpp.h>

#include <cstdint>
#include <string>
#include <vector>

namespace robus::io::h5 {

// Open an existing HDF5 file read-only. Throws InputError naming `path` when the file is
// missing, is not HDF5 (checked by signature), or is truncated/corrupt.
H5::H5File open_read(const std::string& path);

bool exists(const H5::Group& parent, const std::string& name);

// Create a group without modification times (reproducible files).
H5::Group create_group(H5::Group& parent, const std::string& name);

// Datasets are written chunked and deflate-compressed, with an unlimited first dimension so a
// recorder can append. `chunk_rows` is the number of leading-dimension rows per chunk.
void write_f64(H5::Group& g, const std::string& name, const std::vector<double>& data,
               const std::vector<hsize_t>& shape, hsize_t chunk_rows = 4096);
void write_u8(H5::Group& g, const std::string& name, const std::vector<std::uint8_t>& data,
              const std::vector<hsize_t>& shape, hsize_t chunk_rows = 4096);
void write_strings(H5::Group& g, const std::string& name, const std::vector<std::string>& data);

// A chunked, deflate-compressed dataset of `row_shape` rows with an unlimited first dimension,
// grown as rows arrive: a long recording is written as it is read, holding at most one chunk of
// rows in memory. Rows are buffered and written a chunk at a time; flush() (or the destructor's
// caller, before closing the file) writes the rest.
class RowAppender {
 public:
  // `type` is the element type in memory and in the file; `chunk_rows` rows per chunk;
  // `deflate_level` 0 (none) to 9; `shuffle` byte-shuffles before deflating (multi-byte types).
  RowAppender(H5::Group& g, const std::string& name, const H5::PredType& type, std::vector<hsize_t> row_shape,
              hsize_t chunk_rows, int deflate_level, bool shuffle);
  // Appends `n` rows laid out contiguously (row-major, elements of `type`).
  void append(const void* rows, hsize_t n);
  void flush();
  // Appends one row already compressed by the dataset's filter pipeline (a zlib stream of the
  // row, for a dataset of one row per chunk, deflate and no shuffle): stored as the row's chunk
  // without compressing again. Rows appended before are flushed first.
  void append_compressed_row(const void* chunk, std::size_t bytes);
  hsize_t rows() const { return written_ + buffered_; }
  H5::DataSet& dataset() { return ds_; }

 private:
  void write_block(const void* rows, hsize_t n);

  H5::DataSet ds_;
  H5::PredType type_;
  std::vector<hsize_t> row_shape_;
  std::size_t row_bytes_ = 0;
  hsize_t chunk_rows_ = 1;
  hsize_t written_ = 0, buffered_ = 0;
  std::vector<unsigned char> buffer_;
};
void write_string(H5::Group& g, const std::string& name, const std::string& text);

// Readers check rank and (where given, non-zero) trailing dimensions; `file` is used in the
// messages. They throw InputError("file", "/path/name: what is wrong").
std::vector<hsize_t> shape_of(const H5::DataSet& ds);
std::vector<double> read_f64(const H5::Group& g, const std::string& name, const std::string& file,
                             const std::vector<hsize_t>& trailing, std::vector<hsize_t>* shape);
std::vector<std::uint8_t> read_u8(const H5::Group& g, const std::string& name,
                                  const std::string& file, std::vector<hsize_t>* shape);
std::vector<std::string> read_strings(const H5::Group& g, const std::string& name,
                                      const std::string& file);
std::string read_string(const H5::Group& g, const std::string& name, const std::string& file);

void set_attr(H5::H5Object& obj, const std::string& name, const std::string& value);
void set_attr(H5::H5Object& obj, const std::string& name, double value);
void set_attr(H5::H5Object& obj, const std::string& name, const std::vector<double>& value);
bool has_attr(const H5::H5Object& obj, const std::string& name);
std::string get_attr_string(const H5::H5Object& obj, const std::string& name,
                            const std::string& file, const std::string& where);
std::vector<double> get_attr_f64(const H5::H5Object& obj, const std::string& name,
                                 const std::string& file, const std::string& where);

std::string object_path(const H5::H5Location& loc);

}  // namespace robus::io::h5
