// Harness image_file: MetaImage (.mha) and NRRD volumes, by content, through read_image_bytes
// (read_image_file on bytes already in memory). A detached data file is looked up beside the
// temporary directory's input name, where none exists: the reader must refuse it cleanly.
#include "fuzz_support.h"
#include "io/image_file.h"

ROBUS_FUZZ_HARNESS(image_file) {
  const std::string bytes = robus::fuzz::input_bytes(data, size);
  const std::string path = "/nonexistent-robus-fuzz/input.mha";
  return robus::fuzz::read_or_refuse("image_file", path, [&] { robus::io::read_image_bytes(bytes, path); });
}
