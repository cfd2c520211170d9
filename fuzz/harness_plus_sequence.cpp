// Harness plus_sequence: PLUS sequence files (.igs.mha / .seq.nrrd: per-frame timestamps,
// transforms and statuses in the header) through read_image_bytes and plus_sequence_from_image,
// the two halves of read_plus_sequence that compound and sync-frames call.
#include "fuzz_support.h"
#include "volume/tracked_frames.h"

ROBUS_FUZZ_HARNESS(plus_sequence) {
  const std::string bytes = robus::fuzz::input_bytes(data, size);
  const std::string path = "/nonexistent-robus-fuzz/input.igs.mha";
  return robus::fuzz::read_or_refuse("plus_sequence", path, [&] {
    robus::volume::plus_sequence_from_image(robus::io::read_image_bytes(bytes, path), path);
  });
}
