// Harness plus_config: PLUS configuration XML (CoordinateDefinitions, VolumeReconstruction)
// through parse_plus_config, read_plus_config on the text in memory.
#include "fuzz_support.h"
#include "volume/plus_config.h"

ROBUS_FUZZ_HARNESS(plus_config) {
  const std::string text = robus::fuzz::input_bytes(data, size);
  return robus::fuzz::read_or_refuse("plus_config", "input.xml",
                                     [&] { robus::volume::parse_plus_config(text, "input.xml"); });
}
