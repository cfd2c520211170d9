#pragma once
// MetaImage (.mha, .mhd + raw) and NRRD (.nrrd, attached data) files of 8-bit images:
// 3-D volumes and PLUS sequence files (a stack of 2-D frames with per-frame header fields).
//
// Only what robus and the tracked-ultrasound ecosystem (PLUS, 3D Slicer, ITK) need:
// uint8 scalars, raw or zlib/gzip-compressed data, origin/spacing/direction, and the
// free-form header fields that PLUS uses for per-frame data (`Seq_Frame0000_...`). Geometry is
// kept as written: MetaImage `Offset`, `ElementSpacing`, `TransformMatrix`; NRRD
// `space origin`, `space directions`. Both are LPS by the ITK convention; robus writes the
// same numbers into either, so one file opens at the same place as the other in Slicer.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace robus::io {

struct ImageFile {
  std::array<int, 3> size{0, 0, 0};        // columns, rows, slices (frames for a sequence)
  Eigen::Vector3d spacing{1.0, 1.0, 1.0};  // per axis, file units (mm for PLUS/Slicer)
  Eigen::Vector3d origin{0.0, 0.0, 0.0};   // position of voxel (0,0,0)
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();  // column k = direction of axis k
  // Header fields other than the geometry/format ones, in file order (key, value).
  std::vector<std::pair<std::string, std::string>> fields;
  std::vector<std::uint8_t> voxels;        // size[0]*size[1]*size[2], x fastest

  std::size_t voxel_count() const {
    return static_cast<std::size_t>(size[0]) * size[1] * size[2];
  }
  // Value of a header field; nullptr when absent.
  const std::string* field(const std::string& key) const;
  void set_field(const std::string& key, const std::string& value);
};

enum class ImageFormat { kMetaImage, kNrrd };

// From the extension: .mha/.mhd -> MetaImage, .nrrd -> NRRD; otherwise InputError/UsageError
// are the caller's business (returns false).
bool image_format_from_path(const std::string& path, ImageFormat* format);

// The format of an image output at `path`, by its extension as above. Throws UsageError
// ("<path>: output must end in .mha or .nrrd") for any other extension, so that tools can refuse
// a wrong output name before their long work with the same message the writer gives.
ImageFormat image_output_format(const std::string& path);

// Read a MetaImage or NRRD file (by content: "NRRD" magic or MetaImage header). Throws
// InputError(path, what is wrong) on anything malformed: unknown element type, truncated or
// corrupt data, sizes that disagree, non-finite geometry.
//
// What the header may say about where the data are: MetaImage `HeaderSize` (bytes to skip in a
// separate data file, -1 = the data are its last bytes; with ElementDataFile = LOCAL only -1),
// NRRD `line skip` and `byte skip` (of the decompressed data for gzip; -1 = the data are the
// file's last bytes, raw only). Refused with InputError: signed 8-bit data (MET_CHAR, NRRD
// `signed char`/`int8`), ElementDataFile = LIST and file patterns, detached NRRD data.
ImageFile read_image_file(const std::string& path);

// The same reader on the file's bytes, already in memory: `path` names the file in messages and
// is the directory a MetaImage's separate data file (ElementDataFile = NAME) is looked up in.
ImageFile read_image_bytes(const std::string& bytes, const std::string& path);

// Write atomically (temporary + rename); `compress` = zlib (MetaImage) / gzip (NRRD).
void write_image_file(const std::string& path, const ImageFile& image, bool force, bool compress = true);

// Write to an already chosen path (no atomic handling); used by writers that manage the
// temporary file themselves.
void write_image_file_direct(const std::string& path, ImageFormat format, const ImageFile& image,
                             bool compress);

}  // namespace robus::io
