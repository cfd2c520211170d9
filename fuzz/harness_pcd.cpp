// Harness pcd: PCD point clouds (ascii, binary, binary_compressed; through PCL), read by robus's PCD
// reader on the file's bytes as read_point_cloud does for cloud2mesh and the vision tools.
#include "fuzz_support.h"
#include "io/point_cloud_detail.h"

ROBUS_FUZZ_HARNESS(pcd) {
  const std::string bytes = robus::fuzz::input_bytes(data, size);
  return robus::fuzz::read_or_refuse("pcd", "input.pcd", [&] { robus::io::detail::read_pcd("input.pcd", bytes); });
}
