// The whole-file reader every robus input goes through: exact bytes, and errors that name the file.
#include <gtest/gtest.h>

#include <string>

#include "core/errors.h"
#include "core/whole_file.h"
#include "test_support.h"

using namespace robus;

namespace {

// The InputError read_whole_file throws for `path`, or a failure when it throws none.
InputError error_of(const std::string& path) {
  try {
    read_whole_file(path);
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << path << " was read";
  return InputError(path, "");
}

}  // namespace

TEST(CoreWholeFile, ReadsEveryByteUnchanged) {
  const auto dir = test::scratch_dir("whole_file");
  // NUL bytes, CR LF and a byte over 127 survive: the file is read in binary mode.
  std::string bytes("a\0b\r\nc\xff\n", 8);
  // More than one read buffer (64 KiB), with a length that is not a multiple of it.
  for (int i = 0; i < 200000; ++i) bytes += static_cast<char>('0' + i % 10);
  const std::string p = test::write_file(dir, "bytes.bin", bytes);
  const std::string read = read_whole_file(p);
  ASSERT_EQ(read.size(), bytes.size());
  EXPECT_EQ(read, bytes);
}

TEST(CoreWholeFile, EmptyFileIsEmptyString) {
  const std::string p = test::write_file(test::scratch_dir("whole_file"), "empty.txt", "");
  EXPECT_EQ(read_whole_file(p), "");
}

TEST(CoreWholeFile, MissingFileIsAnInputErrorNamingIt) {
  const std::string p = (test::scratch_dir("whole_file") / "absent.json").string();
  const InputError e = error_of(p);
  EXPECT_EQ(e.path(), p);
  EXPECT_EQ(e.code(), ExitCode::kBadInput);
  EXPECT_EQ(std::string(e.what()), p + ": cannot open: No such file or directory");
}

TEST(CoreWholeFile, DirectoryIsAnInputErrorNamingIt) {
  const std::string p = test::scratch_dir("whole_file").string();
  const InputError e = error_of(p);
  EXPECT_EQ(e.path(), p);
  EXPECT_EQ(e.problem(), "is a directory, not a file");
  EXPECT_EQ(std::string(e.what()).rfind(p + ": ", 0), 0u) << e.what();
}
