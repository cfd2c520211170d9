#pragma once
// Helpers shared by the test suites: a scratch directory per suite and process (removed when
// the test program exits), and small file helpers.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

namespace robus::test {

class ScratchDirectories {
 public:
  static const std::filesystem::path& get(const std::string& suite) {
    static ScratchDirectories all;
    auto it = all.dirs_.find(suite);
    if (it == all.dirs_.end()) {
      const auto p = std::filesystem::temp_directory_path() /
                     ("robus_test_" + suite + "_" + std::to_string(::getpid()));
      std::filesystem::remove_all(p);
      std::filesystem::create_directories(p);
      it = all.dirs_.emplace(suite, p).first;
    }
    return it->second;
  }
  ~ScratchDirectories() {
    std::error_code ec;
    for (const auto& [suite, dir] : dirs_) std::filesystem::remove_all(dir, ec);
  }

 private:
  std::map<std::string, std::filesystem::path> dirs_;
};

inline const std::filesystem::path& scratch_dir(const std::string& suite) { return ScratchDirectories::get(suite); }

inline std::string write_file(const std::filesystem::path& dir, const std::string& name, const std::string& bytes) {
  const auto p = (dir / name).string();
  std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
  return p;
}

inline std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

}  // namespace robus::test
