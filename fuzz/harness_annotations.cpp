// Harness annotations: scan annotations (annotations schema) through read_annotations, as trim-scan reads them.
// The reader takes a path: the input is written to a temporary .json first.
#include "fuzz_support.h"
#include "scan/trim.h"

ROBUS_FUZZ_HARNESS(annotations) {
  static robus::fuzz::InputFile file("json");
  const std::string& path = file.write(data, size);
  return robus::fuzz::read_or_refuse("annotations", path, [&] { robus::scan::read_annotations(path); });
}
