// MetaImage / NRRD reading and writing, and refusal of malformed files.
#include <gtest/gtest.h>

#include "core/errors.h"
#include "io/image_file.h"
#include "test_support.h"

using robus::io::ImageFile;

namespace {
ImageFile sample() {
  ImageFile im;
  im.size = {5, 4, 3};
  im.spacing = {0.5, 0.25, 2.0};
  im.origin = {-1.5, 2.25, 10.0};
  im.direction << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  im.voxels.resize(im.voxel_count());
  for (std::size_t i = 0; i < im.voxels.size(); ++i) im.voxels[i] = static_cast<std::uint8_t>(i * 7);
  im.fields.emplace_back("Seq_Frame0000_Timestamp", "1.5");
  return im;
}
}  // namespace

TEST(IoImageFile, RoundTripsMetaImageAndNrrd) {
  const auto dir = robus::test::scratch_dir("image_file");
  for (const char* name : {"a.mha", "a.nrrd"})
    for (bool compress : {true, false}) {
      const std::string p = (dir / name).string();
      const ImageFile in = sample();
      robus::io::write_image_file(p, in, true, compress);
      const ImageFile out = robus::io::read_image_file(p);
      EXPECT_EQ(out.size, in.size) << name;
      EXPECT_EQ(out.voxels, in.voxels) << name;
      EXPECT_NEAR((out.spacing - in.spacing).norm(), 0, 1e-12) << name;
      EXPECT_NEAR((out.origin - in.origin).norm(), 0, 1e-12) << name;
      EXPECT_NEAR((out.direction - in.direction).norm(), 0, 1e-12) << name;
      ASSERT_NE(out.field("Seq_Frame0000_Timestamp"), nullptr) << name;
      EXPECT_EQ(*out.field("Seq_Frame0000_Timestamp"), "1.5");
    }
}

TEST(IoImageFile, RefusesMalformedFiles) {
  const auto dir = robus::test::scratch_dir("image_file");
  const std::string good = (dir / "good.mha").string();
  robus::io::write_image_file(good, sample(), true, true);
  const std::string bytes = robus::test::read_file(good);
  auto expect_bad = [&](const std::string& name, const std::string& content, const std::string& fragment) {
    const std::string p = robus::test::write_file(dir, name, content);
    try {
      robus::io::read_image_file(p);
      ADD_FAILURE() << name << " was accepted";
    } catch (const robus::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  expect_bad("truncated.mha", bytes.substr(0, bytes.size() - 20), "corrupt or truncated");
  expect_bad("noheader.mha", "hello\n", "not a MetaImage");
  std::string shorts = bytes;
  shorts.replace(shorts.find("ElementType = MET_UCHAR"), 23, "ElementType = MET_SHORT");
  expect_bad("short.mha", shorts, "MET_SHORT is not supported");
  std::string dims = bytes;
  dims.replace(dims.find("DimSize = 5 4 3"), 15, "DimSize = 5 x 3");
  expect_bad("dims.mha", dims, "DimSize");
  expect_bad("empty.nrrd", "NRRD0004\ntype: uint8\n", "truncated");
}

TEST(IoImageFile, OutputFormatByExtension) {
  EXPECT_EQ(robus::io::image_output_format("v.mha"), robus::io::ImageFormat::kMetaImage);
  EXPECT_EQ(robus::io::image_output_format("dir/v.MHD"), robus::io::ImageFormat::kMetaImage);
  EXPECT_EQ(robus::io::image_output_format("v.nrrd"), robus::io::ImageFormat::kNrrd);
  for (const char* bad : {"v.png", "v", "v.mha.gz"}) {
    try {
      robus::io::image_output_format(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const robus::UsageError& e) {
      EXPECT_EQ(std::string(e.what()), std::string(bad) + ": output must end in .mha or .nrrd");
    }
  }
  // The writer refuses the same names with the same message, before it creates anything.
  const std::string p = (robus::test::scratch_dir("image_file") / "v.png").string();
  EXPECT_THROW(robus::io::write_image_file(p, sample(), true), robus::UsageError);
  EXPECT_FALSE(std::filesystem::exists(p));
}
