// Harness crop_box: crop boxes (crop-box schema) through read_crop_box, as cloud2mesh reads
// --crop-json. The reader takes a path: the input is written to a temporary .json first.
#include "fuzz_support.h"
#include "io/crop_box.h"

ROBUS_FUZZ_HARNESS(crop_box) {
  static robus::fuzz::InputFile file("json");
  const std::string& path = file.write(data, size);
  return robus::fuzz::read_or_refuse("crop_box", path, [&] { robus::io::read_crop_box(path); });
}
