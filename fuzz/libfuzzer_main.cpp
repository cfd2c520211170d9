// The libFuzzer entry points of one harness program: fuzz/CMakeLists.txt links this with exactly
// one harness_*.cpp, whose ROBUS_FUZZ_HARNESS registered itself.
#include <cstdio>
#include <cstdlib>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (robus::fuzz::harnesses().size() != 1) {
    std::fprintf(stderr, "robus fuzz: %zu harnesses linked into one program (expected 1)\n",
                 robus::fuzz::harnesses().size());
    std::abort();
  }
  robus::fuzz::quiet_logs();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  robus::fuzz::harnesses().front().run(data, size);
  return 0;
}
