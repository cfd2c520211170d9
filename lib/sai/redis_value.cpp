#include "sai/redis_value.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

namespace robus::sai {
namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

// A number or nan/inf at text[i..size), as strtod would read it, copied into a bounded buffer
// first: strtod on the raw bytes could read past `size` (the value is not NUL-terminated).
bool read_number(const char* text, std::size_t size, std::size_t& i, double& value) {
  char buf[64];
  std::size_t n = 0;
  while (i + n < size && n + 1 < sizeof buf) {
    const char c = text[i + n];
    if (c == ',' || c == ']' || is_space(c)) break;
    buf[n++] = c;
  }
  if (n == 0 || n + 1 >= sizeof buf) return false;
  buf[n] = '\0';
  char* end = nullptr;
  value = std::strtod(buf, &end);
  if (end != buf + n) return false;
  i += n;
  return true;
}

}  // namespace

const char* to_string(ValueStatus s) {
  switch (s) {
    case ValueStatus::kOk: return "ok";
    case ValueStatus::kNonFinite: return "non-finite";
    case ValueStatus::kMalformed: return "malformed";
  }
  return "?";
}

ValueStatus parse_vector(const char* text, std::size_t size, double* out, int count) {
  std::size_t i = 0;
  const auto skip = [&] {
    while (i < size && is_space(text[i])) ++i;
  };
  skip();
  if (i >= size || text[i] != '[') return ValueStatus::kMalformed;
  ++i;
  bool finite = true;
  for (int k = 0; k < count; ++k) {
    skip();
    if (k > 0) {
      if (i >= size || text[i] != ',') return ValueStatus::kMalformed;
      ++i;
      skip();
    }
    if (!read_number(text, size, i, out[k])) return ValueStatus::kMalformed;
    if (!std::isfinite(out[k])) finite = false;
  }
  skip();
  if (i >= size || text[i] != ']') return ValueStatus::kMalformed;
  ++i;
  skip();
  if (i != size) return ValueStatus::kMalformed;
  return finite ? ValueStatus::kOk : ValueStatus::kNonFinite;
}

bool parse_counter(const char* text, std::size_t size, long long& out) {
  if (size == 0 || size > 20) return false;
  char buf[24];
  std::memcpy(buf, text, size);
  buf[size] = '\0';
  char* end = nullptr;
  out = std::strtoll(buf, &end, 10);
  return end == buf + size;
}

void format_vector(const double* values, int count, std::string& out) {
  out.clear();
  out.push_back('[');
  char buf[32];
  for (int k = 0; k < count; ++k) {
    if (k > 0) out.push_back(',');
    const int n = std::snprintf(buf, sizeof buf, "%.17g", values[k]);
    out.append(buf, static_cast<std::size_t>(n));
  }
  out.push_back(']');
}

}  // namespace robus::sai
