// Harness ply_mesh: PLY triangle meshes through read_mesh_ply, the reader of plan-path, ribs and
// the report (it takes a path: the input is written to a temporary .ply first).
#include "fuzz_support.h"
#include "io/mesh_io.h"

ROBUS_FUZZ_HARNESS(ply_mesh) {
  static robus::fuzz::InputFile file("ply");
  const std::string& path = file.write(data, size);
  return robus::fuzz::read_or_refuse("ply_mesh", path, [&] { robus::io::read_mesh_ply(path); });
}
