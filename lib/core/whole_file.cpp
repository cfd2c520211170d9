#include "core/whole_file.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/errors.h"

namespace robus {

std::string read_whole_file(const std::string& path) {
  std::error_code ec;
  // Linux opens a directory for reading without complaint and fails only at the first read.
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, "is a directory, not a file");
  errno = 0;
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    const int err = errno;
    throw InputError(path, err ? std::string("cannot open: ") + std::strerror(err) : std::string("cannot open"));
  }
  std::string bytes;
  // The size is only a hint (it is unknown for a pipe, and a file may grow while it is read).
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec) bytes.reserve(static_cast<std::size_t>(size));
  char buf[1 << 16];
  while (f.read(buf, sizeof buf) || f.gcount() > 0) bytes.append(buf, static_cast<std::size_t>(f.gcount()));
  if (f.bad()) throw InputError(path, "read error");
  return bytes;
}

}  // namespace robus
