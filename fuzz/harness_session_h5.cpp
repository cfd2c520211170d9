// Harness session_h5: session HDF5 files through read_session (every stream; HDF5's own faults show as frames in libhdf5).
// The reader takes a path: the input is written to a temporary .h5 first.
#include "fuzz_support.h"
#include "io/session.h"

ROBUS_FUZZ_HARNESS(session_h5) {
  static robus::fuzz::InputFile file("h5");
  const std::string& path = file.write(data, size);
  return robus::fuzz::read_or_refuse("session_h5", path, [&] { robus::io::read_session(path); });
}
