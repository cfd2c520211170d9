// HammingIndex: exact nearest neighbour (ties: lowest index) against a plain brute force.
#include <gtest/gtest.h>

#include <random>
#include <stdexcept>
#include <vector>

#include "image/dhash.h"
#include "image/hamming_index.h"

namespace ri = robus::image;

namespace {

ri::HammingIndex::Match brute(const std::vector<ri::Hash64>& db, ri::Hash64 q) {
  ri::HammingIndex::Match best{0, 65};
  for (std::size_t i = 0; i < db.size(); ++i) {
    const int d = __builtin_popcountll(db[i] ^ q);
    if (d < best.distance) best = {i, d};
  }
  return best;
}

ri::Hash64 flip_bits(ri::Hash64 h, int bits, std::mt19937_64& rng) {
  for (int k = 0; k < bits; ++k) h ^= 1ULL << (rng() % 64);
  return h;
}

}  // namespace

TEST(ImageHammingIndex, MatchesBruteForceOnRandomAndNearDuplicateQueries) {
  std::mt19937_64 rng(20240611);
  std::vector<ri::Hash64> db(5000);
  for (auto& h : db) h = rng();
  // Duplicates and clusters so that ties (lowest index wins) really occur.
  for (int i = 0; i < 300; ++i) db[rng() % db.size()] = db[rng() % db.size()];
  for (int i = 0; i < 300; ++i) db[rng() % db.size()] = flip_bits(db[rng() % db.size()], 1 + rng() % 3, rng);
  // Mostly-zero hashes, like black ultrasound frames.
  for (int i = 0; i < 100; ++i) db[rng() % db.size()] = flip_bits(0, rng() % 4, rng);
  const ri::HammingIndex index(db);
  ASSERT_EQ(index.size(), db.size());

  std::vector<ri::Hash64> queries;
  for (int i = 0; i < 2000; ++i) queries.push_back(rng());                                   // far
  for (int i = 0; i < 3000; ++i) queries.push_back(flip_bits(db[rng() % db.size()], rng() % 12, rng));
  for (int i = 0; i < 200; ++i) queries.push_back(db[rng() % db.size()]);                    // exact
  for (int i = 0; i < 50; ++i) queries.push_back(flip_bits(0, rng() % 6, rng));
  queries.push_back(0);
  queries.push_back(~0ULL);

  int mismatches = 0;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const auto want = brute(db, queries[i]);
    const auto got = index.nearest(queries[i]);
    const auto bf = index.nearest_brute_force(queries[i]);
    if (got.index != want.index || got.distance != want.distance) ++mismatches;
    EXPECT_EQ(got.distance, want.distance) << "query " << i;
    EXPECT_EQ(got.index, want.index) << "query " << i;
    EXPECT_EQ(bf.index, want.index) << "query " << i;
    EXPECT_EQ(bf.distance, want.distance) << "query " << i;
    if (mismatches > 10) break;
  }

  for (int threads : {1, 2, 0}) {
    const auto all = index.nearest_all(queries, threads);
    ASSERT_EQ(all.size(), queries.size());
    for (std::size_t i = 0; i < queries.size(); i += 7) {
      const auto want = brute(db, queries[i]);
      EXPECT_EQ(all[i].index, want.index) << i;
      EXPECT_EQ(all[i].distance, want.distance) << i;
    }
  }
}

TEST(ImageHammingIndex, SmallAndDegenerateIndexes) {
  const ri::HammingIndex empty;
  EXPECT_TRUE(empty.empty());
  EXPECT_THROW(empty.nearest(1), std::logic_error);
  EXPECT_TRUE(empty.nearest_all({}).empty());

  const ri::HammingIndex one({0xdeadbeefULL});
  EXPECT_EQ(one.nearest(0xdeadbeefULL).distance, 0);
  EXPECT_EQ(one.nearest(~0xdeadbeefULL).distance, 64);
  EXPECT_EQ(one.nearest(~0xdeadbeefULL).index, 0u);

  // All equal: the lowest index wins.
  const ri::HammingIndex same(std::vector<ri::Hash64>(100, 42));
  EXPECT_EQ(same.nearest(42).index, 0u);
  EXPECT_EQ(same.nearest(43).index, 0u);
  EXPECT_EQ(same.nearest(43).distance, 1);

  // Equal distance from different buckets: lowest index wins, not first probed.
  const ri::HammingIndex tie({0xffff000000000000ULL, 0x000000000000ffffULL, 0x1ULL});
  EXPECT_EQ(tie.nearest(0).index, 2u);
  EXPECT_EQ(tie.nearest(0xffff00000000ffffULL).index, 0u);
  EXPECT_EQ(tie.nearest(0xffff00000000ffffULL).distance, 16);
}
