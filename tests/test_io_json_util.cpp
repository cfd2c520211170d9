// The JSON spelling of vectors shared by the reports and truth files.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "io/json_util.h"

using robus::io::json_vector;
using robus::io::json_vectors;

TEST(IoJsonUtil, VectorIsXYZArray) {
  const nlohmann::json j = json_vector({1.0, -2.5, 0.0});
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 3u);
  EXPECT_EQ(j.dump(), "[1.0,-2.5,0.0]");
}

TEST(IoJsonUtil, VectorRoundTripsThroughTextExactly) {
  // Values whose shortest decimal is long, tiny, huge or subnormal: the text must give back the
  // same doubles bit for bit, which reports compared across runs rely on.
  const Eigen::Vector3d cases[] = {
      {0.1, 1.0 / 3.0, -2.0 / 7.0},
      {1e-300, -1e300, std::nextafter(1.0, 2.0)},
      {std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max(), -0.0},
      {0.12345678901234567, 6.02214076e23, -9.80665}};
  for (const auto& v : cases) {
    const nlohmann::json back = nlohmann::json::parse(json_vector(v).dump());
    ASSERT_EQ(back.size(), 3u);
    for (int k = 0; k < 3; ++k) {
      const double x = back[static_cast<std::size_t>(k)].get<double>();
      EXPECT_EQ(x, v[k]) << k << ": " << back.dump();
      EXPECT_EQ(std::signbit(x), std::signbit(v[k])) << k;
    }
  }
}

TEST(IoJsonUtil, VectorsKeepOrderAndEmptyIsAnArray) {
  EXPECT_EQ(json_vectors({}).dump(), "[]");
  const std::vector<Eigen::Vector3d> pts = {{1, 2, 3}, {4, 5, 6}};
  const nlohmann::json j = json_vectors(pts);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0], json_vector(pts[0]));
  EXPECT_EQ(j[1].dump(), "[4.0,5.0,6.0]");
}
