#pragma once
// Reading a whole input file into memory: the one reader behind every robus parser that works on
// the file's bytes (images, point clouds, meshes, JSON, PLUS configurations, journals), so that
// every tool reports an unreadable input the same way.
#include <string>

namespace robus {

// Returns the bytes of the file at `path`, exactly as stored (binary mode: no newline
// translation); an empty file gives "". Throws InputError(path, problem) -- the message starts
// with the path -- when the path is a directory ("is a directory, not a file"), cannot be opened
// ("cannot open: " and the system's reason, e.g. "No such file or directory") or a read fails
// part way ("read error").
std::string read_whole_file(const std::string& path);

}  // namespace robus
