// Harness sai_value: the Redis values of the SAI keys as the controller and the drivers parse them
// every cycle: parse_vector for the array keys (joint positions, velocities, torques: 7 values;
// F/T force and moment: 3) and parse_counter for the counters. A value that parses as finite
// must read back bit for bit after format_vector, as robus's own writers rely on.
#include <cstring>

#include "fuzz_support.h"
#include "sai/redis_value.h"

ROBUS_FUZZ_HARNESS(sai_value) {
  robus::fuzz::Outcome outcome;
  outcome.path = "value";
  const char* text = reinterpret_cast<const char*>(data);
  long long counter = 0;
  (void)robus::sai::parse_counter(text, size, counter);
  std::string formatted;
  for (int count : {3, 7}) {
    double values[7], again[7];
    const auto status = robus::sai::parse_vector(text, size, values, count);
    if (status != robus::sai::ValueStatus::kOk) continue;
    outcome.read = true;
    robus::sai::format_vector(values, count, formatted);
    if (robus::sai::parse_vector(formatted.data(), formatted.size(), again, count) != robus::sai::ValueStatus::kOk ||
        std::memcmp(values, again, sizeof(double) * static_cast<std::size_t>(count)) != 0) {
      std::fprintf(stderr, "sai_value: '%s' does not read back after formatting\n", formatted.c_str());
      std::abort();
    }
  }
  if (!outcome.read) outcome.refusal = "value: not an array of 3 or 7 finite numbers";
  return outcome;
}
