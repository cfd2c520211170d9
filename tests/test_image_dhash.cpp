// dHash: bit-for-bit agreement with the Pillow reference (tests/data/dhash/reference.txt,
// produced by scripts/dhash_reference.py), grey conversion, hex/hamming helpers, input
// errors and the threaded file hasher.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "image/dhash.h"

namespace ri = robus::image;

namespace {

const std::string kDir = std::string(ROBUS_TEST_DATA_DIR) + "/dhash/";

std::vector<std::pair<std::string, ri::Hash64>> reference(const std::string& prefix) {
  std::ifstream f(kDir + "reference.txt");
  EXPECT_TRUE(f.good()) << "missing " << kDir << "reference.txt";
  std::vector<std::pair<std::string, ri::Hash64>> out;
  std::string hex, name;
  while (f >> hex >> name) {
    if (name.rfind(prefix, 0) == 0) out.emplace_back(name, ri::from_hex(hex));
  }
  return out;
}

const char* const kIsas[] = {"scalar", "sse2", "avx2", "avx512"};

struct IsaGuard {
  ~IsaGuard() { ri::detail::set_dhash_isa(""); }
};

}  // namespace

TEST(ImageDhash, UltrasoundFramesMatchPillowBitForBit) {
  const auto ref = reference("NwirePhantomFreehand_");
  ASSERT_EQ(ref.size(), 40u);
  ri::DHasher hasher;
  int exact = 0, max_off = 0;
  for (const auto& [name, want] : ref) {
    const ri::Hash64 got = hasher.hash(ri::load_gray(kDir + name));
    const int off = ri::hamming(got, want);
    if (off == 0) ++exact;
    max_off = std::max(max_off, off);
    EXPECT_EQ(ri::to_hex(got), ri::to_hex(want)) << name;
  }
  std::printf("[ dhash    ] %d/40 frames bit-exact, max %d bits off (kernel %s)\n", exact,
              max_off, ri::detail::dhash_isa());
  ::testing::Test::RecordProperty("exact_frames", exact);
  // The requirement is >= 95 % exact and never more than 2 bits off; we expect 100 %.
  EXPECT_GE(exact, 38);
  EXPECT_LE(max_off, 2);
  EXPECT_EQ(exact, 40);
}

TEST(ImageDhash, EveryKernelGivesTheSameBits) {
  IsaGuard guard;
  const auto ref = reference("NwirePhantomFreehand_");
  std::vector<cv::Mat> frames;
  for (const auto& r : ref) frames.push_back(ri::load_gray(kDir + r.first));
  int tested = 0;
  for (const char* isa : kIsas) {
    if (!ri::detail::set_dhash_isa(isa)) continue;
    ++tested;
    ri::DHasher hasher;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      EXPECT_EQ(ri::to_hex(hasher.hash(frames[i])), ri::to_hex(ref[i].second))
          << isa << " " << ref[i].first;
    }
  }
  EXPECT_GE(tested, 2);  // scalar + sse2 at least

  // Random sizes and contents (many ties): every kernel must produce the same 9x8 image.
  std::mt19937 rng(4242);
  for (int trial = 0; trial < 60; ++trial) {
    const int w = 1 + static_cast<int>(rng() % 1100);
    const int h = 1 + static_cast<int>(rng() % 700);
    cv::Mat img(h, w, CV_8UC1);
    const int mode = trial % 3;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const unsigned v = rng();
        img.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(
            mode == 0 ? v & 255 : mode == 1 ? ((v & 31) == 0 ? (v >> 8) % 3 : 0) : (v & 1) * 255);
      }
    }
    std::uint8_t want[72];
    ASSERT_TRUE(ri::detail::set_dhash_isa("scalar"));
    ri::DHasher().resample(img, want);
    for (const char* isa : kIsas) {
      if (!ri::detail::set_dhash_isa(isa)) continue;
      std::uint8_t got[72];
      ri::DHasher().resample(img, got);
      for (int i = 0; i < 72; ++i) {
        ASSERT_EQ(int(got[i]), int(want[i])) << isa << " " << w << "x" << h << " at " << i;
      }
    }
  }
}

TEST(ImageDhash, SyntheticFixturesMatchPillow) {
  // RGB, RGBA, palette (+tRNS, decoded as BGRA), 16-bit grey, 16-bit RGB, JPEG, and
  // sizes that skip one or both resampling passes or upsample.
  const auto ref = reference("synthetic_");
  ASSERT_GE(ref.size(), 10u);
  for (const auto& [name, want] : ref) {
    EXPECT_EQ(ri::to_hex(ri::dhash(ri::load_gray(kDir + name))), ri::to_hex(want)) << name;
  }
}

TEST(ImageDhash, DecodedTypesAreWhatWeExpect) {
  EXPECT_EQ(cv::imread(kDir + "synthetic_rgb.png", cv::IMREAD_UNCHANGED).type(), CV_8UC3);
  EXPECT_EQ(cv::imread(kDir + "synthetic_rgba.png", cv::IMREAD_UNCHANGED).type(), CV_8UC4);
  EXPECT_EQ(cv::imread(kDir + "synthetic_palette.png", cv::IMREAD_UNCHANGED).type(), CV_8UC4);
  EXPECT_EQ(cv::imread(kDir + "synthetic_grey16.png", cv::IMREAD_UNCHANGED).type(), CV_16UC1);
  EXPECT_EQ(cv::imread(kDir + "synthetic_rgb16.png", cv::IMREAD_UNCHANGED).type(), CV_16UC3);
  EXPECT_EQ(cv::imread(kDir + "synthetic_rgb.jpg", cv::IMREAD_UNCHANGED).type(), CV_8UC3);
}

TEST(ImageDhash, PillowGreyConversionByHand) {
  // L = (R*19595 + G*38470 + B*7471 + 0x8000) >> 16, OpenCV order is B, G, R.
  cv::Mat bgr(1, 6, CV_8UC3);
  bgr.at<cv::Vec3b>(0, 0) = {255, 255, 255};  // (255*65536 + 32768) >> 16 = 255
  bgr.at<cv::Vec3b>(0, 1) = {0, 0, 255};      // R: (4996725 + 32768) >> 16 = 76
  bgr.at<cv::Vec3b>(0, 2) = {0, 255, 0};      // G: (9809850 + 32768) >> 16 = 150
  bgr.at<cv::Vec3b>(0, 3) = {255, 0, 0};      // B: (1905105 + 32768) >> 16 = 29
  bgr.at<cv::Vec3b>(0, 4) = {30, 20, 10};     // (195950 + 769400 + 224130 + 32768) >> 16 = 18
  bgr.at<cv::Vec3b>(0, 5) = {0, 0, 0};
  const std::uint8_t want[6] = {255, 76, 150, 29, 18, 0};
  cv::Mat g = ri::to_pillow_gray(bgr);
  ASSERT_EQ(g.type(), CV_8UC1);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(int(g.at<std::uint8_t>(0, i)), int(want[i])) << i;

  cv::Mat bgra(1, 2, CV_8UC4);
  bgra.at<cv::Vec4b>(0, 0) = {30, 20, 10, 0};  // alpha is ignored
  bgra.at<cv::Vec4b>(0, 1) = {0, 255, 0, 77};
  g = ri::to_pillow_gray(bgra);
  EXPECT_EQ(int(g.at<std::uint8_t>(0, 0)), 18);
  EXPECT_EQ(int(g.at<std::uint8_t>(0, 1)), 150);

  // 16-bit grey: Pillow's I -> L clips at 255 instead of scaling.
  cv::Mat g16(1, 5, CV_16UC1);
  const std::uint16_t in16[5] = {0, 254, 255, 256, 65535};
  for (int i = 0; i < 5; ++i) g16.at<std::uint16_t>(0, i) = in16[i];
  g = ri::to_pillow_gray(g16);
  const std::uint8_t want16[5] = {0, 254, 255, 255, 255};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(int(g.at<std::uint8_t>(0, i)), int(want16[i])) << i;

  // 16-bit colour: Pillow keeps the high byte: R=0xFF, G=0x34, B=0x12 ->
  // (255*19595 + 52*38470 + 18*7471 + 32768) >> 16 = 7164411 >> 16 = 109
  cv::Mat c16(1, 1, CV_16UC3);
  c16.at<cv::Vec3w>(0, 0) = {0x12ff, 0x3400, 0xff80};
  EXPECT_EQ(int(ri::to_pillow_gray(c16).at<std::uint8_t>(0, 0)), 109);

  // Grey is passed through (sharing the pixels).
  cv::Mat grey(3, 3, CV_8UC1, cv::Scalar(7));
  EXPECT_EQ(ri::to_pillow_gray(grey).data, grey.data);

  EXPECT_THROW(ri::to_pillow_gray(cv::Mat(2, 2, CV_32FC1)), std::invalid_argument);
  EXPECT_THROW(ri::to_pillow_gray(cv::Mat()), std::invalid_argument);
}

TEST(ImageDhash, HexRoundTripAndHamming) {
  EXPECT_EQ(ri::to_hex(0x0123456789abcdefULL), "0123456789abcdef");
  EXPECT_EQ(ri::to_hex(0), "0000000000000000");
  EXPECT_EQ(ri::to_hex(~0ULL), "ffffffffffffffff");
  EXPECT_EQ(ri::from_hex("0123456789ABCDEF"), 0x0123456789abcdefULL);
  std::mt19937_64 rng(99);
  for (int i = 0; i < 1000; ++i) {
    const ri::Hash64 h = rng();
    EXPECT_EQ(ri::from_hex(ri::to_hex(h)), h);
  }
  for (const char* bad : {"", "0123", "0123456789abcdeg", "0123456789abcdef0", "0x23456789abcdef",
                          " 123456789abcdef", "0123456789abcde-"}) {
    EXPECT_THROW(ri::from_hex(bad), std::invalid_argument) << bad;
  }
  EXPECT_EQ(ri::hamming(0, 0), 0);
  EXPECT_EQ(ri::hamming(0, ~0ULL), 64);
  EXPECT_EQ(ri::hamming(0x8000000000000001ULL, 0), 2);
  EXPECT_EQ(ri::hamming(0xf0f0ULL, 0x0ff0ULL), 8);
}

TEST(ImageDhash, BitOrderIsRowMajorMostSignificantFirst) {
  // 9x8 input: no resampling at all, so the bits are the raw comparisons.
  cv::Mat img(8, 9, CV_8UC1, cv::Scalar(0));
  img.at<std::uint8_t>(0, 1) = 10;  // row 0: col1 > col0 -> first (most significant) bit
  img.at<std::uint8_t>(7, 8) = 10;  // row 7: col8 > col7 -> last bit
  img.at<std::uint8_t>(3, 5) = 1;   // equal neighbours elsewhere give 0 (strict >)
  const ri::Hash64 h = ri::dhash(img);
  // row 0: 1 0 0 0 0 0 0 0 ; row 3: bit col4 (1 > 0) ; row 7: bit col7
  const ri::Hash64 want = (1ULL << 63) | (1ULL << (63 - (3 * 8 + 4))) | 1ULL;
  EXPECT_EQ(ri::to_hex(h), ri::to_hex(want));
}

TEST(ImageDhash, HasherIsReusableAcrossSizesAndStrides) {
  const cv::Mat big = ri::load_gray(kDir + "NwirePhantomFreehand_049.png");
  ri::DHasher hasher;
  const ri::Hash64 a = hasher.hash(big);
  const ri::Hash64 small = hasher.hash(ri::load_gray(kDir + "synthetic_grey_5x3.png"));
  EXPECT_EQ(hasher.hash(big), a);
  EXPECT_EQ(ri::dhash(ri::load_gray(kDir + "synthetic_grey_5x3.png")), small);
  // A non-contiguous view hashes like its copy.
  const cv::Mat roi = big(cv::Rect(13, 7, 700, 500));
  EXPECT_EQ(hasher.hash(roi), hasher.hash(roi.clone()));
  EXPECT_THROW(hasher.hash(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(hasher.hash(cv::Mat(10, 10, CV_8UC3)), std::invalid_argument);
}

namespace {
void expect_input_error(const std::string& path, const std::string& fragment) {
  try {
    ri::load_gray(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const robus::InputError& e) {
    EXPECT_EQ(e.path(), path);
    EXPECT_EQ(e.code(), robus::ExitCode::kBadInput);
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(ImageDhash, UnreadableInputsThrowInputError) {
  expect_input_error(kDir + "not_an_image.png", "not a PNG/JPEG/BMP image");
  expect_input_error(kDir + "truncated.png", "cannot decode PNG");
  expect_input_error(kDir + "does_not_exist.png", "cannot open");
  expect_input_error(std::string(ROBUS_TEST_DATA_DIR), "cannot read");

  const std::string tmp = ::testing::TempDir() + "robus_dhash_empty.png";
  { std::ofstream(tmp, std::ios::binary); }
  expect_input_error(tmp, "empty file");
  // A JPEG cut in half.
  std::ifstream jf(kDir + "synthetic_rgb.jpg", std::ios::binary);
  std::string jpeg((std::istreambuf_iterator<char>(jf)), std::istreambuf_iterator<char>());
  const std::string cut = ::testing::TempDir() + "robus_dhash_cut.jpg";
  std::ofstream(cut, std::ios::binary) << jpeg.substr(0, jpeg.size() / 2);
  expect_input_error(cut, "truncated JPEG");
  std::remove(tmp.c_str());
  std::remove(cut.c_str());
}

TEST(ImageDhash, HashFilesKeepsOrderAndReportsTheFirstFailure) {
  const auto ref = reference("NwirePhantomFreehand_");
  std::vector<std::string> paths;
  for (const auto& r : ref) paths.push_back(kDir + r.first);
  for (int threads : {1, 2, 0, 7}) {
    const auto got = ri::hash_files(paths, threads);
    ASSERT_EQ(got.size(), ref.size());
    for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], ref[i].second) << i;
  }
  EXPECT_TRUE(ri::hash_files({}).empty());

  auto bad = paths;
  bad.insert(bad.begin() + 5, kDir + "not_an_image.png");
  bad.insert(bad.begin() + 20, kDir + "truncated.png");
  for (int threads : {1, 2}) {
    try {
      ri::hash_files(bad, threads);
      ADD_FAILURE() << "no error";
    } catch (const robus::InputError& e) {
      EXPECT_EQ(e.path(), kDir + "not_an_image.png");
    }
  }
}
