// The inputs the fuzzers found (tests/data/fuzz-regressions/<harness>/), replayed through the same
// harnesses (fuzz/harness_*.cpp, compiled into this test program) in the ordinary build: each must
// now be refused the way robus refuses bad input -- an InputError or UsageError whose message
// names the input -- with no crash and no other exception (the harness aborts on those).
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "fuzz_support.h"
#include "test_support.h"

namespace {

const std::filesystem::path kRegressions = std::filesystem::path(ROBUS_TEST_DATA_DIR) / "fuzz-regressions";

const robus::fuzz::Harness* harness_named(const std::string& name) {
  for (const auto& h : robus::fuzz::harnesses())
    if (name == h.name) return &h;
  return nullptr;
}

}  // namespace

TEST(FuzzRegressions, EveryDirectoryHasItsHarness) {
  ASSERT_TRUE(std::filesystem::is_directory(kRegressions));
  for (const auto& dir : std::filesystem::directory_iterator(kRegressions)) {
    if (dir.is_directory()) {
      EXPECT_NE(harness_named(dir.path().filename().string()), nullptr) << dir.path() << " has no harness";
    }
  }
}

TEST(FuzzRegressions, EveryInputIsRefusedCleanly) {
  std::size_t replayed = 0;
  for (const auto& dir : std::filesystem::directory_iterator(kRegressions)) {
    const robus::fuzz::Harness* h = harness_named(dir.path().filename().string());
    if (!h) continue;
    for (const auto& file : std::filesystem::directory_iterator(dir.path())) {
      if (file.path().filename() == "README.md") continue;
      const std::string bytes = robus::test::read_file(file.path().string());
      const auto outcome = h->run(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
      EXPECT_FALSE(outcome.read) << h->name << ": " << file.path() << " was read";
      EXPECT_EQ(outcome.refusal.rfind(outcome.path + ": ", 0), 0u)
          << h->name << ": " << file.path() << ": the refusal does not name the input: " << outcome.refusal;
      ++replayed;
    }
  }
  EXPECT_GT(replayed, 0u);
}
