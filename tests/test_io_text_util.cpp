// The text helpers of the PCD, PLY and mesh readers and writers.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "io/text_util.h"

namespace text = robus::io::text;
using Lines = std::vector<std::string>;

TEST(IoTextUtil, SplitLinesDropsLineBreaksAndCarriageReturns) {
  EXPECT_EQ(text::split_lines(""), Lines{});
  EXPECT_EQ(text::split_lines("one"), Lines{"one"});
  EXPECT_EQ(text::split_lines("a\r\nb\nc"), (Lines{"a", "b", "c"}));
  // A trailing line break ends with an empty line; so does an empty line in the middle.
  EXPECT_EQ(text::split_lines("a\n\nb\n"), (Lines{"a", "", "b", ""}));
  // Only a '\r' right before the break goes.
  EXPECT_EQ(text::split_lines("a\rb\r\r\n"), (Lines{"a\rb\r", ""}));
}

TEST(IoTextUtil, JoinLinesUndoesSplitLines) {
  EXPECT_EQ(text::join_lines({}), "");
  EXPECT_EQ(text::join_lines({""}), "");
  EXPECT_EQ(text::join_lines({"a", "", "b"}), "a\n\nb");
  for (const std::string s : {"one", "a\nb", "a\n\nb\n", "\n"}) EXPECT_EQ(text::join_lines(text::split_lines(s)), s) << s;
}

TEST(IoTextUtil, SplitWhitespace) {
  EXPECT_EQ(text::split_ws(""), Lines{});
  EXPECT_EQ(text::split_ws(" \t "), Lines{});
  EXPECT_EQ(text::split_ws("  FIELDS x\ty  z "), (Lines{"FIELDS", "x", "y", "z"}));
}

TEST(IoTextUtil, StrictNumbers) {
  std::uint64_t u = 0;
  EXPECT_TRUE(text::parse_u64("18446744073709551615", u));
  EXPECT_EQ(u, std::numeric_limits<std::uint64_t>::max());
  for (const char* bad : {"", "-1", "+1", " 1", "1 ", "18446744073709551616", "1e3"})
    EXPECT_FALSE(text::parse_u64(bad, u)) << bad;
  double d = 0;
  EXPECT_TRUE(text::parse_double("+2.5", d));
  EXPECT_EQ(d, 2.5);
  EXPECT_TRUE(text::parse_double("4.9e-324", d));  // subnormal: read as strtod reads it
  EXPECT_EQ(d, std::numeric_limits<double>::denorm_min());
  for (const char* bad : {"", "+", "1.5x", " 1", "1,5"}) EXPECT_FALSE(text::parse_double(bad, d)) << bad;
}

TEST(IoTextUtil, NumbersAndBinaryValuesRoundTrip) {
  std::string out;
  text::append_number(out, 0.1);
  out += ' ';
  text::append_number(out, 0.1f);
  EXPECT_EQ(out, "0.1 0.1");
  for (const double v : {1.0 / 3.0, -1e-300, 6.02214076e23}) {
    std::string s;
    text::append_number(s, v);
    double back = 0;
    ASSERT_TRUE(text::parse_double(s, back)) << s;
    EXPECT_EQ(back, v) << s;
  }
  std::string bin;
  text::append_binary(bin, std::int32_t(-2));
  text::append_binary(bin, 1.5f);
  ASSERT_EQ(bin.size(), 8u);
  EXPECT_EQ(bin.substr(0, 4), std::string("\xfe\xff\xff\xff", 4));  // little-endian
  float f = 0;
  std::memcpy(&f, bin.data() + 4, 4);
  EXPECT_EQ(f, 1.5f);
}

TEST(IoTextUtil, QuoteCutsLongText) {
  EXPECT_EQ(text::quote("abc"), "'abc'");
  EXPECT_EQ(text::quote(std::string(70, 'x')), "'" + std::string(60, 'x') + "...'");
  EXPECT_TRUE(text::printable("a\tb"));
  EXPECT_FALSE(text::printable(std::string("a\0b", 3)));
  EXPECT_FALSE(text::printable("a\x7f"));
}
