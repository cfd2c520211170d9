#pragma once
// An axis-aligned crop box from a JSON file ({"min": [x, y, z], "max": [x, y, z]}, metres, in the
// cloud's frame; schemas/crop-box.schema.json): cloud2mesh --crop-json.
#include <Eigen/Core>
#include <string>

namespace robus::io {

struct CropBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d max = Eigen::Vector3d::Zero();  // m
};

// Reads and checks the box: InputError naming the file when it is not JSON, does not match the
// crop-box schema, or a min is not below its max (or not finite).
CropBox read_crop_box(const std::string& path);

}  // namespace robus::io
