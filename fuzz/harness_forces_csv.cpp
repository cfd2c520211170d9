// Harness forces_csv: force series CSV (t,fx,fy,fz) through load_force_series, as pod-extract reads them.
// The reader takes a path: the input is written to a temporary .csv first.
#include "fuzz_support.h"
#include "force/pod_series.h"

ROBUS_FUZZ_HARNESS(forces_csv) {
  static robus::fuzz::InputFile file("csv");
  const std::string& path = file.write(data, size);
  return robus::fuzz::read_or_refuse("forces_csv", path, [&] { robus::force::load_force_series(path); });
}
