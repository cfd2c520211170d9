// Harness ply_cloud: PLY point clouds (ascii and binary), read by robus's PLY cloud reader on the
// file's bytes as read_point_cloud does.
#include "fuzz_support.h"
#include "io/point_cloud_detail.h"

ROBUS_FUZZ_HARNESS(ply_cloud) {
  const std::string bytes = robus::fuzz::input_bytes(data, size);
  return robus::fuzz::read_or_refuse("ply_cloud", "input.ply",
                                     [&] { robus::io::detail::read_ply_cloud("input.ply", bytes); });
}
