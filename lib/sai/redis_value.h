#pragma once
// The values of the SAI keys: plain Redis strings holding JSON-style arrays, "[v0,v1,...]".
// SAI's writers print with 6 significant digits (the Franka driver, %g) or 6 decimals
// (SaiCommon, %f); robus writes every double so that it reads back bit for bit (%.17g) and
// reads both styles. The parser takes no allocation and never reads past `size`: it runs on
// every cycle, on bytes another program wrote.
#include <cstddef>
#include <string>

namespace robus::sai {

enum class ValueStatus {
  kOk,         // `count` finite numbers
  kNonFinite,  // the right count, some of them nan or inf (as a C++ stream prints them)
  kMalformed,  // not an array of `count` numbers
};
const char* to_string(ValueStatus status);

// "[1.5, -2e-3, 3]" -> out[0..count). On kNonFinite the non-finite entries are NaN or +-inf.
ValueStatus parse_vector(const char* text, std::size_t size, double* out, int count);

// An integer counter ("42"); false when the text is not one.
bool parse_counter(const char* text, std::size_t size, long long& out);

// Appends "[v0,v1,...]" with %.17g to `out` (cleared first; its capacity is reused).
void format_vector(const double* values, int count, std::string& out);

}  // namespace robus::sai
