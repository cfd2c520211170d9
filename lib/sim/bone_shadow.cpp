#include "sim/bone_shadow.h"

#include <cmath>
#include <limits>

namespace robus::sim {

BoneShadowTruth bone_shadow_truth(const Phantom& ph, const ProbeGeometry& g, const Eigen::Isometry3d& pose,
                                  const Eigen::Matrix4d& image_to_probe, double spacing, int width, int height,
                                  const BoneShadowOptions& o) {
  const double R = g.radius_m, D = g.depth_m, half = 0.5 * g.fov_rad;
  const int na = std::max(2, o.angles);
  constexpr double kNone = std::numeric_limits<double>::infinity();
  // Per beam direction: contact of its element and the radius (from the apex) where it first meets bone.
  std::vector<double> bone_r(static_cast<std::size_t>(na), kNone);
  std::vector<char> contact(static_cast<std::size_t>(na), 0);
  const Eigen::Vector3d apex(0.0, 0.0, R);
  for (int a = 0; a < na; ++a) {
    const double th = -half + g.fov_rad * a / (na - 1);
    const Eigen::Vector3d d(std::sin(th), 0.0, -std::cos(th));
    const Eigen::Vector3d e = pose * (apex + R * d);
    contact[a] = ph.in_footprint(e.x(), e.z()) && e.y() >= 0.0 && e.y() <= ph.skin_height(e.x(), e.z()) + g.contact_tolerance_m;
    if (!contact[a]) continue;
    for (double r = R; r <= R + D; r += o.step_m)
      if (ph.is_bone(pose * (apex + r * d))) {
        bone_r[a] = r;
        break;
      }
  }
  BoneShadowTruth out;
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  out.shadow.assign(n, 0);
  out.fan.assign(n, 0);
  for (int row = 0; row < height; ++row)
    for (int col = 0; col < width; ++col) {
      const Eigen::Vector4d p = image_to_probe * Eigen::Vector4d(col * spacing, row * spacing, 0.0, 1.0);
      const double dx = p.x(), dz = p.z() - R;
      const double r = std::hypot(dx, dz), th = std::atan2(dx, -dz);
      if (std::abs(th) > half + 1e-12 || r < R - 1e-12 || r > R + D + 1e-12) continue;
      const int a = static_cast<int>(std::lround((th + half) / g.fov_rad * (na - 1)));
      if (a < 0 || a >= na || !contact[a]) continue;
      const std::size_t i = static_cast<std::size_t>(row) * width + col;
      out.fan[i] = 255;
      if (r >= bone_r[a] + o.below_surface_m) out.shadow[i] = 255;
    }
  return out;
}

}  // namespace robus::sim
