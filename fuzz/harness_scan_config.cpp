// Harness scan_config: scan configurations (scan-config schema) through read_scan_config, as execute-scan reads --config.
// The reader takes a path: the input is written to a temporary .json first.
#include "fuzz_support.h"
#include "scan/scan_config.h"

ROBUS_FUZZ_HARNESS(scan_config) {
  static robus::fuzz::InputFile file("json");
  const std::string& path = file.write(data, size);
  return robus::fuzz::read_or_refuse("scan_config", path, [&] { robus::scan::read_scan_config(path); });
}
