#include "io/crop_box.h"

#include "core/errors.h"
#include "io/json_schema.h"

namespace robus::io {

CropBox read_crop_box(const std::string& path) {
  const auto doc = read_json_file(path);
  validate_input_json(doc, "crop-box", path);
  CropBox box;
  for (int k = 0; k < 3; ++k) {
    box.min[k] = doc["min"][static_cast<std::size_t>(k)].get<double>();
    box.max[k] = doc["max"][static_cast<std::size_t>(k)].get<double>();
  }
  if (!box.min.allFinite() || !box.max.allFinite() || (box.min.array() >= box.max.array()).any())
    throw InputError(path, "every min must be finite and below its max");
  return box;
}

}  // namespace robus::io
