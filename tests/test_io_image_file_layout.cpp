// Where MetaImage and NRRD headers put their data (MetaImage HeaderSize, NRRD line skip and byte
// skip, -1 = data at the end of the file) and the layouts robus refuses instead of misreading
// (signed 8-bit data, ElementDataFile = LIST and file patterns): issue 18's weak spots.
#include <gtest/gtest.h>

#include <zlib.h>

#include "core/errors.h"
#include "io/image_file.h"
#include "test_support.h"

namespace {

// A 3 x 2 x 1 image whose voxels are 10, 20, ... 60: a misplaced start shows in every voxel.
const std::string kVoxels = std::string("\x0a\x14\x1e\x28\x32\x3c", 6);
const std::vector<std::uint8_t> kExpected{10, 20, 30, 40, 50, 60};

std::string metaimage_header(const std::string& extra, const std::string& data_file) {
  return "ObjectType = Image\nNDims = 2\nDimSize = 3 2\nElementType = MET_UCHAR\n" + extra +
         "ElementDataFile = " + data_file + "\n";
}

std::string nrrd_header(const std::string& extra, const std::string& encoding = "raw") {
  return "NRRD0004\ntype: uint8\ndimension: 2\nsizes: 3 2\nencoding: " + encoding + "\n" + extra + "\n";
}

std::string gzip(const std::string& raw) {
  z_stream zs{};
  EXPECT_EQ(deflateInit2(&zs, 6, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(256 + raw.size() * 2, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(raw.data()));
  zs.avail_in = static_cast<uInt>(raw.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&zs, Z_FINISH), Z_STREAM_END);
  out.resize(out.size() - zs.avail_out);
  deflateEnd(&zs);
  return out;
}

std::vector<std::uint8_t> voxels_of(const std::string& name, const std::string& bytes, const std::string& raw_name = "",
                                    const std::string& raw = "") {
  const auto dir = robus::test::scratch_dir("image_file_layout");
  if (!raw_name.empty()) robus::test::write_file(dir, raw_name, raw);
  return robus::io::read_image_file(robus::test::write_file(dir, name, bytes)).voxels;
}

// The InputError message of reading `bytes` as `name`; fails the test when it is read or when the
// message does not name `named` (the header itself unless given: a separate data file otherwise).
std::string refusal(const std::string& name, const std::string& bytes, const std::string& named = "") {
  const auto dir = robus::test::scratch_dir("image_file_layout");
  const std::string path = robus::test::write_file(dir, name, bytes);
  try {
    robus::io::read_image_file(path);
  } catch (const robus::InputError& e) {
    EXPECT_NE(e.path().find(named.empty() ? name : named), std::string::npos) << e.what();
    return e.what();
  }
  ADD_FAILURE() << name << " was read";
  return "";
}

}  // namespace

TEST(IoImageFileLayout, MetaImageHeaderSizeSkipsBytesOfTheDataFile) {
  EXPECT_EQ(voxels_of("skip.mhd", metaimage_header("HeaderSize = 5\n", "skip.raw"), "skip.raw", "JUNK!" + kVoxels),
            kExpected);
  // -1: the data are the file's last bytes, whatever comes before them.
  EXPECT_EQ(voxels_of("end.mhd", metaimage_header("HeaderSize = -1\n", "end.raw"), "end.raw", "a 17 byte header." + kVoxels),
            kExpected);
  EXPECT_EQ(voxels_of("end.mha", metaimage_header("HeaderSize = -1\n", "LOCAL") + "padding" + kVoxels), kExpected);
  // Without HeaderSize the data file starts with the data.
  EXPECT_EQ(voxels_of("plain.mhd", metaimage_header("", "plain.raw"), "plain.raw", kVoxels), kExpected);
}

TEST(IoImageFileLayout, MetaImageRefusesWhatItCannotPlace) {
  EXPECT_NE(refusal("skip-local.mha", metaimage_header("HeaderSize = 4\n", "LOCAL") + "1234" + kVoxels)
                .find("HeaderSize 4 with ElementDataFile = LOCAL"),
            std::string::npos);
  robus::test::write_file(robus::test::scratch_dir("image_file_layout"), "short.raw", "JUNK!" + kVoxels.substr(0, 2));
  EXPECT_NE(refusal("short.mhd", metaimage_header("HeaderSize = 5\n", "short.raw"), "short.raw").find("truncated"),
            std::string::npos);
  EXPECT_NE(refusal("bad-skip.mha", metaimage_header("HeaderSize = -2\n", "LOCAL") + kVoxels).find("HeaderSize '-2'"),
            std::string::npos);
  EXPECT_NE(refusal("list.mha", metaimage_header("", "LIST 2D") + "slice0.raw\nslice1.raw\n").find("LIST"),
            std::string::npos);
  EXPECT_NE(refusal("pattern.mha", metaimage_header("", "slice%03d.raw 0 1 1")).find("file pattern"), std::string::npos);
  const std::string signed_image = "ObjectType = Image\nNDims = 2\nDimSize = 3 2\nElementType = MET_CHAR\n"
                                   "ElementDataFile = LOCAL\n" + kVoxels;
  EXPECT_NE(refusal("signed.mha", signed_image).find("MET_CHAR (signed 8-bit) is not supported"), std::string::npos);
}

TEST(IoImageFileLayout, NrrdLineSkipAndByteSkip) {
  EXPECT_EQ(voxels_of("lines.nrrd", nrrd_header("line skip: 2\n") + "first line\nsecond\n" + kVoxels), kExpected);
  EXPECT_EQ(voxels_of("bytes.nrrd", nrrd_header("byte skip: 3\n") + "xyz" + kVoxels), kExpected);
  EXPECT_EQ(voxels_of("both.nrrd", nrrd_header("line skip: 1\nbyte skip: 2\n") + "a line\nxy" + kVoxels), kExpected);
  EXPECT_EQ(voxels_of("end.nrrd", nrrd_header("byte skip: -1\n") + "anything at all" + kVoxels), kExpected);
  // gzip: the byte skip counts decompressed bytes, the line skip lines of the file as stored.
  EXPECT_EQ(voxels_of("gz.nrrd", nrrd_header("byte skip: 4\n", "gzip") + gzip("skip" + kVoxels)), kExpected);
  EXPECT_EQ(voxels_of("gzlines.nrrd", nrrd_header("line skip: 1\n", "gzip") + "note\n" + gzip(kVoxels)), kExpected);
}

TEST(IoImageFileLayout, NrrdRefusesWhatItCannotPlace) {
  EXPECT_NE(refusal("gzend.nrrd", nrrd_header("byte skip: -1\n", "gzip") + gzip(kVoxels)).find("needs raw encoding"),
            std::string::npos);
  EXPECT_NE(refusal("toomany.nrrd", nrrd_header("line skip: 3\n") + "one\n" + kVoxels).find("line skip 3"),
            std::string::npos);
  EXPECT_NE(refusal("negline.nrrd", nrrd_header("line skip: -1\n") + kVoxels).find("line skip '-1'"), std::string::npos);
  EXPECT_NE(refusal("skippast.nrrd", nrrd_header("byte skip: 4\n") + kVoxels).find("truncated"), std::string::npos);
  for (const char* type : {"signed char", "int8"}) {
    std::string h = nrrd_header("");
    h.replace(h.find("uint8"), 5, type);
    EXPECT_NE(refusal("signed.nrrd", h + kVoxels).find("(signed 8-bit) is not supported"), std::string::npos) << type;
  }
}

TEST(IoImageFileLayout, FromBytesReadsLikeTheFile) {
  const std::string bytes = nrrd_header("byte skip: 3\n") + "xyz" + kVoxels;
  EXPECT_EQ(robus::io::read_image_bytes(bytes, "memory.nrrd").voxels, kExpected);
  try {
    robus::io::read_image_bytes(bytes.substr(0, bytes.size() - 1), "memory.nrrd");
    ADD_FAILURE() << "a truncated image was read";
  } catch (const robus::InputError& e) {
    EXPECT_EQ(e.path(), "memory.nrrd");
  }
}
