// Harness calibration: freehand probe calibrations (freehand-calibration schema) through read_calibration, as record-freehand reads them.
// The reader takes a path: the input is written to a temporary .json first.
#include "fuzz_support.h"
#include "record/calibration.h"

ROBUS_FUZZ_HARNESS(calibration) {
  static robus::fuzz::InputFile file("json");
  const std::string& path = file.write(data, size);
  return robus::fuzz::read_or_refuse("calibration", path, [&] { robus::record::read_calibration(path); });
}
