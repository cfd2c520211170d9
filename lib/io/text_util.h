#pragma once
// Text helpers of the file readers and writers in lib/io (PCD, PLY point clouds and meshes):
// splitting lines and fields, strict number parsing, and appending numbers and raw values to
// an output buffer. They work on bytes already in memory and never throw: the callers know the
// file and the line a problem belongs to and report it.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

// The binary PCD and PLY data robus writes and reads are IEEE little-endian, as the host's.
static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE float sizes expected");
#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "robus point-cloud and mesh I/O assumes a little-endian host"
#endif

namespace robus::io::text {

// The fields of `s` separated by runs of spaces and tabs (no empty fields).
std::vector<std::string> split_ws(const std::string& s);

// The lines of `s` split at '\n', each without its line break and a trailing '\r'; a trailing
// '\n' ends with an empty last line. "" gives no lines, not one empty line.
std::vector<std::string> split_lines(const std::string& s);

// The lines joined with '\n' between them (none after the last): the inverse of split_lines for
// lines without line breaks of their own. No lines give "".
std::string join_lines(const std::vector<std::string>& lines);

// True when `line` has no control characters other than tab (a header line, not binary data).
bool printable(const std::string& line);

// `s` in single quotes for a message, cut to `max` characters and "..." when longer.
std::string quote(const std::string& s, std::size_t max = 60);

// The whole of `s` as a non-negative decimal integer; false on anything else (sign, spaces,
// overflow, empty).
bool parse_u64(const std::string& s, std::uint64_t& v);

// The whole of [b, e) (or `s`) as a number, with an optional leading '+'; values out of the
// double range and subnormals are read as strtod reads them. False when anything else is there.
bool parse_double(const char* b, const char* e, double& v);
bool parse_double(const std::string& s, double& v);

// Appends the shortest decimal text that reads back as exactly `v` (std::to_chars).
void append_number(std::string& out, double v);
void append_number(std::string& out, float v);

// Appends the bytes of `v` in host order (little-endian on every host robus supports).
template <typename T>
void append_binary(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

}  // namespace robus::io::text
