#include "core/atomic_output.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "core/errors.h"

namespace fs = std::filesystem;

namespace robus {

void check_output_writable(const std::string& path, bool force) {
  if (path.empty()) throw UsageError("output path is empty");
  if (path == "-") return;
  std::error_code ec;
  if (fs::exists(path, ec) && !force)
    throw UsageError(path + ": output exists (use --force to overwrite)");
  if (fs::is_directory(path, ec)) throw UsageError(path + ": output is a directory");
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, ec))
    throw UsageError(path + ": output directory " + parent.string() + " does not exist");
}

AtomicOutput::AtomicOutput(std::string path, bool force) : path_(std::move(path)) {
  check_output_writable(path_, force);
  if (is_stdout()) return;
  const fs::path target(path_);
  // The temporary keeps the target's extension so format-by-extension writers still work.
  temp_path_ = (target.parent_path() / ("." + target.stem().string() + ".tmp" +
                                        std::to_string(::getpid()) + target.extension().string()))
                   .string();
}

AtomicOutput::~AtomicOutput() {
  if (!committed_ && !temp_path_.empty()) std::remove(temp_path_.c_str());
}

void AtomicOutput::commit() {
  if (is_stdout() || committed_) {
    committed_ = true;
    return;
  }
  std::error_code ec;
  fs::rename(temp_path_, path_, ec);
  if (ec) throw RuntimeFailure(path_ + ": cannot move output into place: " + ec.message());
  committed_ = true;
}

void write_text_output(const std::string& path, const std::string& text, bool force) {
  if (path == "-") {
    std::cout << text;
    std::cout.flush();
    return;
  }
  AtomicOutput out(path, force);
  {
    std::ofstream f(out.temp_path(), std::ios::binary);
    if (!f) throw RuntimeFailure(path + ": cannot open for writing");
    f << text;
    f.flush();
    if (!f) throw RuntimeFailure(path + ": write failed");
  }
  out.commit();
}

std::string file_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

}  // namespace robus
