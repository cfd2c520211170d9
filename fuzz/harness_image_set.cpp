// Harness image_set: PNG, JPEG and BMP images (by signature; OpenCV's decoders) through
// hash_sources, as dhash-compare reads an image set (written to a temporary .png first).
#include "fuzz_support.h"
#include "image/image_set.h"

ROBUS_FUZZ_HARNESS(image_set) {
  static robus::fuzz::InputFile file("png");
  const std::string& path = file.write(data, size);
  return robus::fuzz::read_or_refuse("image_set", path, [&] {
    const std::vector<robus::image::ImageSource> sources{{path, std::nullopt}};
    robus::image::hash_sources(sources, 1);
  });
}
