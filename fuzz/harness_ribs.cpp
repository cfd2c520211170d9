// Harness ribs: rib delineations (ribs schema) through read_rib_boundary, as plan-sweep reads them.
// The reader takes a path: the input is written to a temporary .json first.
#include "fuzz_support.h"
#include "plan/rib_sweeps.h"

ROBUS_FUZZ_HARNESS(ribs) {
  static robus::fuzz::InputFile file("json");
  const std::string& path = file.write(data, size);
  return robus::fuzz::read_or_refuse("ribs", path, [&] { robus::plan::read_rib_boundary(path); });
}
