// The PLUS configuration reader on XML that the old hand-written parser got wrong (issue 18):
// a UTF-8 byte-order mark, character references, deep nesting; and counts that must be whole.
#include <gtest/gtest.h>

#include "core/errors.h"
#include "volume/plus_config.h"

using robus::volume::parse_plus_config;

namespace {

const char* kConfig = R"(<?xml version="1.0" encoding="UTF-8"?>
<PlusConfiguration version="2.1">
  <!-- a comment -->
  <CoordinateDefinitions>
    <Transform From="Im&#97;ge" To="Pr&#x6F;be" Matrix="0.1 0 0 1  0 0.1 0 2  0 0 0.1 3  0 0 0 1" />
  </CoordinateDefinitions>
  <VolumeReconstruction OutputSpacing="0.5 0.5 0.5" SkipInterval="2" CompoundingMode="MEAN">
    <HoleFilling><HoleFillingElement Type="GAUSSIAN" Size="5" Stdev="0.5" /></HoleFilling>
  </VolumeReconstruction>
</PlusConfiguration>
)";

std::string refusal(const std::string& text) {
  try {
    parse_plus_config(text, "config.xml");
  } catch (const robus::InputError& e) {
    EXPECT_EQ(e.path(), "config.xml");
    return e.problem();
  }
  ADD_FAILURE() << "accepted";
  return "";
}

}  // namespace

TEST(VolumePlusConfig, ReadsCharacterReferencesAndAByteOrderMark) {
  for (const std::string& text : {std::string(kConfig), "\xEF\xBB\xBF" + std::string(kConfig)}) {
    const auto cfg = parse_plus_config(text, "config.xml");
    ASSERT_EQ(cfg.transforms.count("ImageToProbe"), 1u);  // "Im&#97;ge" is "Image", "Pr&#x6F;be" "Probe"
    EXPECT_DOUBLE_EQ(cfg.transforms.at("ImageToProbe")(0, 0), 0.1);
    EXPECT_DOUBLE_EQ(cfg.transforms.at("ImageToProbe")(2, 3), 3.0);
    ASSERT_TRUE(cfg.reconstruction);
    EXPECT_EQ(cfg.reconstruction->skip_interval, 2);
    EXPECT_EQ(cfg.reconstruction->line, 7);
    ASSERT_EQ(cfg.reconstruction->hole_filling.size(), 1u);
    EXPECT_EQ(cfg.reconstruction->hole_filling[0].size, 5);
    EXPECT_EQ(cfg.reconstruction->hole_filling[0].line, 8);
  }
}

TEST(VolumePlusConfig, RefusesDeepNestingWithoutExhaustingTheStack) {
  std::string deep = "<PlusConfiguration>";
  for (int i = 0; i < 100000; ++i) deep += "<a>";
  const std::string problem = refusal(deep);
  EXPECT_NE(problem.find("malformed XML"), std::string::npos) << problem;
  EXPECT_NE(problem.find("DEPTH"), std::string::npos) << problem;
}

TEST(VolumePlusConfig, RefusesMalformedInput) {
  EXPECT_NE(refusal("<PlusConfiguration><Transform></PlusConfiguration>").find("malformed XML"), std::string::npos);
  EXPECT_NE(refusal("<Other/>").find("root element is <Other>"), std::string::npos);
  EXPECT_NE(refusal("").find("malformed XML"), std::string::npos);
  std::string huge = kConfig;
  huge.replace(huge.find("SkipInterval=\"2\""), 16, "SkipInterval=\"1e300\"");
  EXPECT_NE(refusal(huge).find("SkipInterval: 1"), std::string::npos);  // not cast to int (undefined)
  std::string half = kConfig;
  half.replace(half.find("Size=\"5\""), 8, "Size=\"2.5\"");
  EXPECT_NE(refusal(half).find("line 8: <HoleFillingElement> Size"), std::string::npos) << refusal(half);
}
