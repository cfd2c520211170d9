#include "sim/phantom.h"

#include "io/mesh_io.h"

#include <algorithm>
#include <cmath>

namespace robus::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

inline double gauss2(double dx, double dz, double sigma) {
  return std::exp(-(dx * dx + dz * dz) / (2.0 * sigma * sigma));
}

// Echo properties per tissue. Echogenicity is the mean backscatter amplitude; attenuation in
// dB/(cm MHz) (soft tissue ~0.5-0.7, fluid ~0.05); bone reflects and shadows.
const TissueProperties kProperties[] = {
    /* outside      */ {0.00f, 0.0f, 0.0005f, false},
    /* fat          */ {0.32f, 0.6f, 0.0006f, false},
    /* soft tissue  */ {0.45f, 0.7f, 0.0005f, false},
    /* liver        */ {0.55f, 0.5f, 0.0004f, false},
    /* gallbladder  */ {0.03f, 0.05f, 0.0005f, false},
    /* pancreas     */ {0.68f, 0.6f, 0.0004f, false},
    /* kidney       */ {0.40f, 0.7f, 0.0005f, false},
    /* aorta        */ {0.02f, 0.15f, 0.0005f, false},
    /* ivc          */ {0.03f, 0.15f, 0.0005f, false},
    /* rib          */ {1.00f, 20.0f, 0.0003f, true},
    /* sternum      */ {1.00f, 20.0f, 0.0003f, true},
    /* spine        */ {1.00f, 20.0f, 0.0003f, true},
    /* echogenic    */ {0.92f, 0.6f, 0.0004f, false},
    /* cyst         */ {0.02f, 0.05f, 0.0005f, false},
    /* hypoechoic   */ {0.20f, 0.6f, 0.0005f, false},
};
static_assert(sizeof(kProperties) / sizeof(kProperties[0]) == static_cast<std::size_t>(Tissue::kCount));

const char* const kNames[] = {"outside", "fat", "soft_tissue", "liver", "gallbladder", "pancreas",
                              "kidney", "aorta", "ivc", "rib", "sternum", "spine",
                              "lesion_echogenic", "cyst", "lesion_hypoechoic"};

constexpr double kSternumHalfWidth = 0.018;
constexpr double kSternumThickness = 0.008;

}  // namespace

const char* tissue_name(Tissue t) { return kNames[static_cast<int>(t)]; }

bool Ellipsoid::contains(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - center;
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double lx = c * d.x() - s * d.z(), lz = s * d.x() + c * d.z();
  const double u = lx / semi_axes.x(), v = d.y() / semi_axes.y(), w = lz / semi_axes.z();
  return u * u + v * v + w * w <= 1.0;
}

double Ellipsoid::volume() const { return 4.0 / 3.0 * kPi * semi_axes.prod(); }

bool Vessel::contains(const Eigen::Vector3d& p) const {
  if (p.z() < z0 || p.z() > z1) return false;
  const double dx = p.x() - x, dy = p.y() - y;
  return dx * dx + dy * dy <= radius * radius;
}

double Lesion::volume() const { return kPi / 6.0 * diameter * diameter * diameter; }

double SkinMesh::area() const {
  double a = 0.0;
  for (const auto& t : triangles)
    a += 0.5 * (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).norm();
  return a;
}

Phantom::Phantom(const PhantomOptions& options) : o_(options) {
  using V = Eigen::Vector3d;
  // Organs (centres, semi-axes in m). The liver fills the right upper quadrant, partly under
  // the ribs; the kidneys lie posteriorly either side of the spine.
  organs_ = {
      {"gallbladder", Tissue::kGallbladder, V(0.040, 0.108, -0.008), V(0.014, 0.013, 0.034), 0.35},
      {"liver", Tissue::kLiver, V(0.055, 0.088, 0.075), V(0.078, 0.046, 0.078), -0.15},
      {"pancreas", Tissue::kPancreas, V(-0.012, 0.078, 0.008), V(0.068, 0.012, 0.017), -0.20},
      {"right_kidney", Tissue::kKidney, V(0.078, 0.055, -0.012), V(0.026, 0.022, 0.054), 0.15},
      {"left_kidney", Tissue::kKidney, V(-0.076, 0.056, 0.002), V(0.026, 0.022, 0.054), -0.15},
  };
  vessels_ = {
      {"aorta", Tissue::kAorta, -0.016, 0.060, 0.011, -o_.half_length, 0.12},
      {"ivc", Tissue::kIvc, 0.020, 0.062, 0.012, -o_.half_length, 0.11},
  };
  lesions_ = o_.lesions ? *o_.lesions : default_lesions();
}

std::vector<Lesion> Phantom::default_lesions() {
  using V = Eigen::Vector3d;
  return {
      {"hepatic_metastasis", "echogenic", "liver", Tissue::kLesionEchogenic, V(0.068, 0.088, 0.026), 0.020},
      {"hepatic_cyst", "cyst", "liver", Tissue::kCyst, V(0.095, 0.100, 0.105), 0.012},
      {"renal_cyst", "cyst", "left_kidney", Tissue::kCyst, V(-0.078, 0.060, 0.018), 0.014},
      {"hepatic_hypoechoic", "hypoechoic", "liver", Tissue::kLesionHypoechoic, V(0.020, 0.080, 0.110), 0.015},
      {"pancreatic_hypoechoic", "hypoechoic", "pancreas", Tissue::kLesionHypoechoic, V(-0.040, 0.078, 0.006), 0.012},
  };
}

double Phantom::half_width(double z, bool right) const {
  const double u = z / o_.half_length;
  return (right ? o_.half_width_right : o_.half_width_left) * (1.0 + 0.06 * u - 0.05 * u * u);
}

double Phantom::crown_height(double z) const {
  const double u = z / o_.half_length;
  return o_.height * (1.0 + 0.05 * u - 0.10 * u * u);
}

double Phantom::rib_margin_z(double x) const {
  const double a = x >= 0.0 ? o_.margin_a_right : o_.margin_a_left;
  return o_.xiphoid_z - a * std::pow(std::abs(x), o_.margin_gamma);
}

double Phantom::bumps(double x, double z) const {
  double b = 0.0;
  b -= 0.004 * gauss2(x, z + 0.030, 0.010);             // umbilicus
  b -= 0.003 * gauss2(x, z - 0.040, 0.025);             // epigastric hollow below the xiphoid
  b += 0.006 * gauss2(x - 0.060, z + 0.090, 0.050);     // lower-right bulge (asymmetry)
  const double dm = z - rib_margin_z(x);
  b += 0.004 * std::exp(-dm * dm / (2.0 * 0.012 * 0.012));  // ridge along the costal margin
  return b;
}

bool Phantom::in_footprint(double x, double z) const {
  if (std::abs(z) > o_.half_length) return false;
  return std::abs(x) < half_width(z, x >= 0.0);
}

double Phantom::skin_height(double x, double z) const {
  if (!in_footprint(x, z)) return -1.0;
  const double w = half_width(z, x >= 0.0);
  const double r = std::pow(std::abs(x) / w, o_.exponent_lateral);
  return (crown_height(z) + bumps(x, z)) * std::pow(std::max(0.0, 1.0 - r), 1.0 / o_.exponent_vertical);
}

Eigen::Vector3d Phantom::skin_normal(double x, double z) const {
  const double h = 1e-5;
  auto S = [&](double xx, double zz) { return skin_height(xx, zz); };
  double x0 = x - h, x1 = x + h, z0 = z - h, z1 = z + h;
  if (!in_footprint(x1, z)) x1 = x;
  if (!in_footprint(x0, z)) x0 = x;
  if (!in_footprint(x, z1)) z1 = z;
  if (!in_footprint(x, z0)) z0 = z;
  const double dsdx = x1 > x0 ? (S(x1, z) - S(x0, z)) / (x1 - x0) : 0.0;
  const double dsdz = z1 > z0 ? (S(x, z1) - S(x, z0)) / (z1 - z0) : 0.0;
  return Eigen::Vector3d(-dsdx, 1.0, -dsdz).normalized();
}

bool Phantom::inside_body(const Eigen::Vector3d& p) const {
  if (p.y() < 0.0) return false;
  const double s = skin_height(p.x(), p.z());
  return s > 0.0 && p.y() < s;
}

double Phantom::depth_below_skin(const Eigen::Vector3d& p) const {
  const double s = skin_height(p.x(), p.z());
  if (s < 0.0) return -1.0;
  const Eigen::Vector3d n = skin_normal(p.x(), p.z());
  return (s - p.y()) * n.y();  // n.y = 1 / |(-dS/dx, 1, -dS/dz)|
}

std::optional<RayHit> Phantom::raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                       double tmax) const {
  // Slab test against the bounding box, then march and bisect on inside_body().
  const Eigen::Vector3d lo = box_min(), hi = box_max();
  double t0 = 0.0, t1 = tmax;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(dir[k]) < 1e-15) {
      if (origin[k] < lo[k] || origin[k] > hi[k]) return std::nullopt;
      continue;
    }
    double a = (lo[k] - origin[k]) / dir[k], b = (hi[k] - origin[k]) / dir[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return std::nullopt;
  }
  constexpr double kStep = 0.0015;
  double prev = t0;
  if (inside_body(origin + t0 * dir)) {
    // The ray enters the bounding box where the box and the body share a face: the end
    // faces z = +-L (a ray starting inside the body is refused by the caller's tmax logic).
    if (t0 <= 0.0) return std::nullopt;
    RayHit hit;
    hit.t = t0;
    hit.point = origin + t0 * dir;
    hit.normal = Eigen::Vector3d(0.0, 0.0, hit.point.z() > 0 ? 1.0 : -1.0);
    return hit;
  }
  for (double t = t0 + kStep;; t += kStep) {
    const double tt = std::min(t, t1);
    if (inside_body(origin + tt * dir)) {
      double a = prev, b = tt;
      for (int i = 0; i < 30; ++i) {
        const double m = 0.5 * (a + b);
        (inside_body(origin + m * dir) ? b : a) = m;
      }
      RayHit hit;
      hit.t = b;
      hit.point = origin + b * dir;
      const double s = skin_height(hit.point.x(), hit.point.z());
      if (std::abs(hit.point.z()) > o_.half_length - 1e-4 && s - hit.point.y() > 2e-4)
        hit.normal = Eigen::Vector3d(0.0, 0.0, hit.point.z() > 0 ? 1.0 : -1.0);  // end face
      else
        hit.normal = skin_normal(hit.point.x(), hit.point.z());
      return hit;
    }
    prev = tt;
    if (tt >= t1) break;
  }
  return std::nullopt;
}

SkinMesh Phantom::skin_mesh(int n_theta, int n_z) const {
  SkinMesh m;
  const double p = o_.exponent_lateral, q = o_.exponent_vertical;
  for (int j = 0; j <= n_z; ++j) {
    const double z = -o_.half_length + 2.0 * o_.half_length * j / n_z;
    for (int i = 0; i <= n_theta; ++i) {
      const double th = kPi * i / n_theta;
      const double c = std::cos(th), s = std::sin(th);
      const bool right = c >= 0.0;
      const double x = (right ? 1.0 : -1.0) * half_width(z, right) * std::pow(std::abs(c), 2.0 / p);
      // Points at the table (theta 0, pi) sit exactly on the footprint edge.
      const double y = (crown_height(z) + bumps(x, z)) * std::pow(std::abs(s), 2.0 / q);
      m.vertices.emplace_back(x, y, z);
    }
  }
  const int row = n_theta + 1;
  for (int j = 0; j < n_z; ++j) {
    for (int i = 0; i < n_theta; ++i) {
      const int a = j * row + i, b = a + 1, c = a + row, d = c + 1;
      // Counter-clockwise seen from outside (normals up/out).
      m.triangles.emplace_back(a, b, d);
      m.triangles.emplace_back(a, d, c);
    }
  }
  m.normals = io::vertex_normals(m.vertices, m.triangles, Eigen::Vector3d::UnitY());
  return m;
}

bool Phantom::in_rib_bone(const Eigen::Vector3d& p, double depth) const {
  const double r = o_.rib_radius;
  if (depth < o_.skin_to_bone || depth > o_.skin_to_bone + 2.0 * r) return false;
  const double zr = p.z() - rib_margin_z(p.x());
  if (zr < 0.0) return false;
  if (std::abs(p.x()) < kSternumHalfWidth) return false;  // the sternum is on the midline
  // Ribs run parallel to the margin: measure across them, not along z.
  const double a = p.x() >= 0.0 ? o_.margin_a_right : o_.margin_a_left;
  const double slope = a * o_.margin_gamma * std::pow(std::abs(p.x()), o_.margin_gamma - 1.0);
  const double u = zr / std::sqrt(1.0 + slope * slope);
  const double local = u - std::floor(u / o_.rib_pitch) * o_.rib_pitch;
  const double dl = local - r, dd = depth - (o_.skin_to_bone + r);
  return dl * dl + dd * dd <= r * r;
}

bool Phantom::is_bone(const Eigen::Vector3d& p) const {
  return properties(tissue_at(p)).bone;
}

Tissue Phantom::tissue_at(const Eigen::Vector3d& p) const {
  if (!inside_body(p)) return Tissue::kOutside;
  return tissue_at_depth(p, depth_below_skin(p));
}

Tissue Phantom::tissue_at_depth(const Eigen::Vector3d& p, double depth) const {
  if (depth <= 0.0 || p.y() < 0.0 || std::abs(p.z()) > o_.half_length) return Tissue::kOutside;
  // Spine: vertebral bodies along z near the table.
  {
    const double dx = p.x(), dy = p.y() - 0.035;
    if (dx * dx + dy * dy < 0.018 * 0.018) return Tissue::kSpine;
  }
  if (depth < o_.skin_to_bone + 2.0 * o_.rib_radius && over_ribs(p.x(), p.z())) {
    if (std::abs(p.x()) < kSternumHalfWidth) {
      if (depth >= o_.skin_to_bone && depth <= o_.skin_to_bone + kSternumThickness) return Tissue::kSternum;
    } else if (in_rib_bone(p, depth)) {
      return Tissue::kRib;
    }
  }
  for (const auto& l : lesions_)
    if ((p - l.center).squaredNorm() <= 0.25 * l.diameter * l.diameter) return l.tissue;
  for (const auto& v : vessels_)
    if (v.contains(p)) return v.tissue;
  for (const auto& o : organs_)
    if (o.contains(p)) return o.tissue;
  return depth < o_.fat_thickness ? Tissue::kFat : Tissue::kSoftTissue;
}

const TissueProperties& Phantom::properties(Tissue t) { return kProperties[static_cast<int>(t)]; }

std::vector<Eigen::Vector3d> Phantom::rib_boundary(bool right, double step) const {
  std::vector<Eigen::Vector3d> pts;
  for (double ax = 0.0;; ax += step) {
    const double x = right ? ax : -ax;
    const double z = rib_margin_z(x);
    // Stop where the margin reaches the flank (the surface turns steeply toward the table) or
    // the end of the phantom.
    if (z < -o_.half_length || !in_footprint(x, z) || ax > 0.9 * half_width(z, right)) break;
    pts.push_back(skin_point(x, z));
  }
  return pts;
}

double Phantom::soft_stiffness(double x, double z) const {
  const double w = half_width(z, x >= 0.0);
  const double dx = x - o_.deformable_center.x(), dz = z - o_.deformable_center.y();
  const double soft = 1.0 - o_.deformable_softening * gauss2(dx, dz, o_.deformable_radius);
  return o_.k_soft * (1.0 + 0.25 * (x / w) * (x / w)) * soft;
}

double Phantom::contact_stiffness(double x, double z) const {
  const double ks = soft_stiffness(x, z);
  const double w = 0.5 * (1.0 + std::tanh((z - rib_margin_z(x)) / o_.rib_transition));
  return ks + (o_.k_rib - ks) * w;
}

Eigen::Vector3d Phantom::box_min() const {
  return {-o_.half_width_left * 1.02, 0.0, -o_.half_length};
}

Eigen::Vector3d Phantom::box_max() const {
  return {o_.half_width_right * 1.02, o_.height * 1.1, o_.half_length};
}

}  // namespace robus::sim
