// Harness path_json: planned paths (path schema) through read_path_reference, as execute-scan reads --path (force cap 20 N).
// The reader takes a path: the input is written to a temporary .json first.
#include "fuzz_support.h"
#include "scan/reference_trajectory.h"

ROBUS_FUZZ_HARNESS(path_json) {
  static robus::fuzz::InputFile file("json");
  const std::string& path = file.write(data, size);
  return robus::fuzz::read_or_refuse("path_json", path, [&] { robus::scan::read_path_reference(path, 20.0); });
}
