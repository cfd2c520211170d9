// igtl-test-client HOST PORT [CONNECT_TIMEOUT_S [IDLE_TIMEOUT_S]]: connects to an OpenIGTLink
// server with libopenigtlink alone (tests/igtl_test_client.h), reads until the server hangs up,
// and prints what it received as JSON on stdout: counts by type, bad CRCs, the device names,
// the image sizes and spacings, whether every rotation was orthonormal and the timestamps never
// went back. For the CLI tests of `execute-scan --serve-igtl`. Exit 1 when it never connected.
#include <cstdio>
#include <iostream>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "igtl_test_client.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: igtl-test-client HOST PORT [CONNECT_TIMEOUT_S [IDLE_TIMEOUT_S]]\n";
    return 2;
  }
  const std::string host = argv[1];
  const int port = std::atoi(argv[2]);
  const double connect_s = argc > 3 ? std::atof(argv[3]) : 30.0;
  const double idle_s = argc > 4 ? std::atof(argv[4]) : 30.0;
  const robus::test::IgtlReceived r = robus::test::igtl_receive(host, port, connect_s, idle_s, false);

  std::set<std::string> transform_names, image_names, image_sizes;
  std::set<std::vector<float>> spacings;
  double worst_orthonormality = 0.0;
  bool monotonic = true;
  double last_t = -1.0;
  for (const auto& t : r.transforms) {
    transform_names.insert(t.name);
    const Eigen::Matrix3d R = t.matrix.topLeftCorner<3, 3>();
    worst_orthonormality = std::max(worst_orthonormality, (R.transpose() * R - Eigen::Matrix3d::Identity()).norm());
    monotonic = monotonic && t.timestamp >= last_t;
    last_t = t.timestamp;
  }
  bool grey = true;
  for (const auto& i : r.images) {
    image_names.insert(i.name);
    image_sizes.insert(std::to_string(i.size[0]) + "x" + std::to_string(i.size[1]) + "x" + std::to_string(i.size[2]));
    spacings.insert({i.spacing[0], i.spacing[1], i.spacing[2]});
    grey = grey && i.scalar_type == igtl::ImageMessage::TYPE_UINT8 && i.components == 1;
  }
  nlohmann::json out = {{"connected", r.connected},
                        {"transforms", r.transforms.size()},
                        {"images", r.images.size()},
                        {"bad_crc", r.bad_crc},
                        {"other", r.other},
                        {"transform_names", transform_names},
                        {"image_names", image_names},
                        {"image_sizes", image_sizes},
                        {"image_spacings_mm", spacings},
                        {"images_grey_8bit", grey},
                        {"worst_rotation_orthonormality", worst_orthonormality},
                        {"transform_timestamps_monotonic", monotonic}};
  if (!r.transforms.empty()) {
    const auto& a = r.transforms.front().matrix;
    const auto& b = r.transforms.back().matrix;
    out["first_translation_mm"] = {a(0, 3), a(1, 3), a(2, 3)};
    out["last_translation_mm"] = {b(0, 3), b(1, 3), b(2, 3)};
  }
  std::cout << out.dump() << "\n";
  return r.connected ? 0 : 1;
}
