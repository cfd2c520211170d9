#include "sim/stereo_camera.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include <opencv2/calib3d.hpp>

#include "core/errors.h"
#include "core/parallel_for.h"

namespace robus::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNoHit = std::numeric_limits<double>::infinity();

using Rgb = std::array<double, 3>;

// ----- counter-based random numbers: one independent stream per pixel -------------------------

inline std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

class PixelRng {
 public:
  PixelRng(std::uint64_t seed, std::uint64_t pixel) : key_(mix64(mix64(seed) ^ (pixel * 0xd1b54a32d192ed03ULL))) {}
  // Uniform in [0, 1).
  double uniform() { return static_cast<double>(mix64(key_ + 0x9e3779b97f4a7c15ULL * ++counter_) >> 11) * 0x1.0p-53; }
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  std::uint64_t key_;
  std::uint64_t counter_ = 0;
};

// ----- analytic scene objects -----------------------------------------------------------------

struct SceneHit {
  double t = kNoHit;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();
  SurfaceLabel label = SurfaceLabel::kCount;
  Rgb color{0, 0, 0};
};

// A box rotated about +y by `yaw`.
struct Box {
  Eigen::Vector3d center, half;
  double yaw;
  SurfaceLabel label;
  Rgb color;

  void intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, SceneHit& best) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    // World -> local: rotate by -yaw about y.
    auto to_local = [&](const Eigen::Vector3d& v) { return Eigen::Vector3d(c * v.x() - s * v.z(), v.y(), s * v.x() + c * v.z()); };
    const Eigen::Vector3d lo = to_local(o - center), ld = to_local(d);
    double t0 = -kNoHit, t1 = kNoHit;
    int axis = -1;
    double sign = 1.0;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(ld[k]) < 1e-15) {
        if (std::abs(lo[k]) > half[k]) return;
        continue;
      }
      double a = (-half[k] - lo[k]) / ld[k], b = (half[k] - lo[k]) / ld[k];
      const double sg = ld[k] > 0 ? -1.0 : 1.0;  // the face entered first faces the ray
      if (a > b) std::swap(a, b);
      if (a > t0) {
        t0 = a;
        axis = k;
        sign = sg;
      }
      t1 = std::min(t1, b);
      if (t0 > t1) return;
    }
    if (axis < 0 || t0 <= 1e-9 || t0 >= best.t) return;
    Eigen::Vector3d ln = Eigen::Vector3d::Zero();
    ln[axis] = sign;
    best.t = t0;
    best.normal = Eigen::Vector3d(c * ln.x() + s * ln.z(), ln.y(), -s * ln.x() + c * ln.z());  // local -> world
    best.label = label;
    best.color = color;
  }
};

// A vertical cylinder (axis parallel to y) with flat caps.
struct Cylinder {
  double x, z, radius, y0, y1;
  SurfaceLabel label;
  Rgb color;

  void intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, SceneHit& best) const {
    const double ox = o.x() - x, oz = o.z() - z;
    const double a = d.x() * d.x() + d.z() * d.z();
    if (a > 1e-15) {
      const double b = ox * d.x() + oz * d.z(), cc = ox * ox + oz * oz - radius * radius;
      const double disc = b * b - a * cc;
      if (disc >= 0.0) {
        const double t = (-b - std::sqrt(disc)) / a;  // entering the side
        const double y = o.y() + t * d.y();
        if (t > 1e-9 && t < best.t && y >= y0 && y <= y1) {
          best.t = t;
          best.normal = Eigen::Vector3d(ox + t * d.x(), 0.0, oz + t * d.z()) / radius;
          best.label = label;
          best.color = color;
        }
      }
    }
    if (std::abs(d.y()) > 1e-15) {
      for (double yc : {y1, y0}) {
        const double t = (yc - o.y()) / d.y();
        if (t <= 1e-9 || t >= best.t) continue;
        const double px = ox + t * d.x(), pz = oz + t * d.z();
        if (px * px + pz * pz > radius * radius) continue;
        // Only the cap facing the ray can be entered.
        const double ny = yc == y1 ? 1.0 : -1.0;
        if (ny * d.y() >= 0.0) continue;
        best.t = t;
        best.normal = Eigen::Vector3d(0.0, ny, 0.0);
        best.label = label;
        best.color = color;
      }
    }
  }
};

struct Scene {
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;
  bool floor = false;
  double floor_y = 0.0;
  Rgb floor_color{96, 90, 84};

  SceneHit intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    SceneHit best;
    for (const auto& b : boxes) b.intersect(o, d, best);
    for (const auto& c : cylinders) c.intersect(o, d, best);
    if (floor && d.y() < -1e-15) {
      const double t = (floor_y - o.y()) / d.y();
      if (t > 1e-9 && t < best.t) {
        best.t = t;
        best.normal = Eigen::Vector3d::UnitY();
        best.label = SurfaceLabel::kFloor;
        best.color = floor_color;
      }
    }
    return best;
  }
};

Scene build_scene(const StereoCameraOptions& o) {
  Scene s;
  if (o.table) {
    s.boxes.push_back({Eigen::Vector3d(0.0, -0.5 * o.table_thickness_m, 0.5 * (o.table_z_min_m + o.table_z_max_m)),
                       Eigen::Vector3d(o.table_half_width_m, 0.5 * o.table_thickness_m,
                                       0.5 * (o.table_z_max_m - o.table_z_min_m)),
                       0.0, SurfaceLabel::kTable, {158, 160, 166}});
  }
  if (o.clutter) {
    // A cardboard box on the patient's right, a gel bottle and a folded towel on the left.
    s.boxes.push_back({Eigen::Vector3d(0.275, 0.045, 0.06), Eigen::Vector3d(0.05, 0.045, 0.07), 0.30,
                       SurfaceLabel::kBox, {186, 146, 96}});
    s.boxes.push_back({Eigen::Vector3d(-0.27, 0.006, -0.14), Eigen::Vector3d(0.08, 0.006, 0.11), -0.15,
                       SurfaceLabel::kTowel, {122, 186, 162}});
    s.cylinders.push_back({-0.26, 0.11, 0.028, 0.0, 0.17, SurfaceLabel::kBottle, {46, 112, 200}});
    s.cylinders.push_back({-0.26, 0.11, 0.012, 0.17, 0.195, SurfaceLabel::kBottle, {236, 236, 232}});
  }
  s.floor = o.floor;
  s.floor_y = o.floor_y_m;
  return s;
}

const Rgb kSkin{228, 178, 152};

// Range at which the ray enters the body through one of its vertical end faces z = +-L (from
// outside the phantom's z range), or infinity.
double end_face_entry(const Phantom& ph, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  const double L = ph.options().half_length;
  for (double zf : {-L, L}) {
    const bool outside = zf < 0 ? o.z() < zf : o.z() > zf;
    const bool toward = zf < 0 ? d.z() > 1e-12 : d.z() < -1e-12;
    if (!outside || !toward) continue;
    const double t = (zf - o.z()) / d.z();
    const Eigen::Vector3d p = o + t * d;
    if (p.y() < 0.0) continue;
    const double s = ph.skin_height(p.x(), zf);
    if (s > 0.0 && p.y() < s) return t;
  }
  return kNoHit;
}

void check_options(const StereoCameraOptions& o) {
  auto bad = [](const std::string& why) { throw UsageError("stereo camera: " + why); };
  if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384) bad("image size must be 1..16384 pixels");
  if (!(o.fov_h_rad > 0.0 && o.fov_h_rad < kPi)) bad("horizontal field of view must be in (0, 180) degrees");
  if (!(o.baseline_m > 0.0)) bad("baseline must be positive");
  if (!(o.disparity_sigma_px >= 0.0)) bad("disparity sigma must be >= 0");
  if (!(o.min_range_m >= 0.0 && o.max_range_m > o.min_range_m)) bad("need 0 <= min range < max range");
  if (!(o.grazing_cut_deg > 0.0 && o.grazing_cut_deg <= 90.0)) bad("grazing cut must be in (0, 90] degrees");
  if (!(o.grazing_onset_deg >= 0.0 && o.grazing_onset_deg < o.grazing_cut_deg)) bad("grazing onset must be below the cut");
  for (double p : {o.dropout_probability, o.flying_pixel_probability, o.outlier_probability})
    if (!(p >= 0.0 && p <= 1.0)) bad("probabilities must be in [0, 1]");
  if (!(o.color_noise >= 0.0)) bad("colour noise must be >= 0");
  if (!o.position.allFinite() || !o.look_at.allFinite() || !o.up.allFinite()) bad("pose must be finite");
  if ((o.look_at - o.position).norm() < 1e-9) bad("look_at equals the camera position");
  const Eigen::Vector3d f = (o.look_at - o.position).normalized();
  if (o.up.norm() < 1e-12 || f.cross(o.up.normalized()).norm() < 1e-6) bad("up vector is parallel to the viewing direction");
}

// Per-pixel result of the geometric pass.
struct RawHit {
  double t = kNoHit;       // range along the unit ray
  double z = kNoHit;       // depth along the optical axis
  Eigen::Vector3f normal{0, 1, 0};
  SurfaceLabel label = SurfaceLabel::kCount;
  Rgb color{0, 0, 0};
  bool valid() const { return label != SurfaceLabel::kCount; }
};

struct OutPixel {
  bool keep = false;
  Eigen::Vector3f point;
  std::array<std::uint8_t, 3> color;
  SurfaceLabel label;
};

struct Counters {
  std::size_t misses = 0, grazing = 0, random = 0, flying = 0, outliers = 0;
};

// Rows of an image on the shared pool (core/parallel_for.h): each row is independent and
// written by one worker, so the image does not depend on the thread count.
template <typename F>
void parallel_rows(int rows, int threads, F&& body) {
  parallel_for(static_cast<std::size_t>(rows), threads, [&](std::size_t v) { body(static_cast<int>(v)); });
}

}  // namespace

const char* surface_label_name(SurfaceLabel l) {
  static const char* const names[] = {"phantom_skin", "phantom_end_face", "table", "floor", "box",
                                      "bottle", "towel", "flying_pixel", "outlier"};
  const int i = static_cast<int>(l);
  return i >= 0 && i < static_cast<int>(SurfaceLabel::kCount) ? names[i] : "unknown";
}

double focal_length_px(const StereoCameraOptions& o) {
  return o.focal_px > 0.0 ? o.focal_px : 0.5 * o.width / std::tan(0.5 * o.fov_h_rad);
}

Eigen::Matrix3d camera_rotation(const StereoCameraOptions& o) {
  const Eigen::Vector3d f = (o.look_at - o.position).normalized();
  const Eigen::Vector3d u = o.up.normalized();
  const Eigen::Vector3d down = -(u - u.dot(f) * f).normalized();
  const Eigen::Vector3d right = down.cross(f);
  Eigen::Matrix3d R;
  R.col(0) = right;
  R.col(1) = down;
  R.col(2) = f;
  return R;
}

double depth_sigma_m(const StereoCameraOptions& o, double z) {
  return z * z / (focal_length_px(o) * o.baseline_m) * o.disparity_sigma_px;
}

io::PointCloud render_cloud(const Phantom& phantom, const StereoCameraOptions& o, StereoRenderInfo* info) {
  const auto start = std::chrono::steady_clock::now();
  check_options(o);
  const int W = o.width, H = o.height;
  const std::size_t npix = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  const double f = focal_length_px(o), cx = 0.5 * W, cy = 0.5 * H;
  const Eigen::Matrix3d R = camera_rotation(o);
  const Eigen::Vector3d fwd = R.col(2), cam = o.position;
  const Scene scene = build_scene(o);
  const double half_length = phantom.options().half_length;
  const int threads = std::min(resolve_threads(o.threads), 64);

  auto ray_dir = [&](int u, int v) {
    return (R * Eigen::Vector3d((u + 0.5 - cx) / f, (v + 0.5 - cy) / f, 1.0)).normalized();
  };

  // Pass 1: the true first surface along every pixel ray.
  std::vector<RawHit> raw(npix);
  parallel_rows(H, threads, [&](int v) {
    for (int u = 0; u < W; ++u) {
      const Eigen::Vector3d d = ray_dir(u, v);
      SceneHit best = scene.intersect(cam, d);
      const double tmax = std::isfinite(best.t) ? best.t : o.max_range_m / std::max(1e-6, d.dot(fwd));
      if (const double te = end_face_entry(phantom, cam, d); te < best.t) {
        // The vertical end faces are planes: intersected exactly here (Phantom::raycast at
        // commit 6daa420 reported no hit for rays entering the body through them).
        best.t = te;
        best.normal = Eigen::Vector3d(0.0, 0.0, d.z() > 0.0 ? -1.0 : 1.0);
        best.label = SurfaceLabel::kPhantomEndFace;
        best.color = kSkin;
      } else if (auto h = phantom.raycast(cam, d, tmax); h && h->t < best.t) {
        best.t = h->t;
        best.normal = h->normal;
        const bool end_face = std::abs(h->normal.z()) > 0.999 && std::abs(h->point.z()) > half_length - 1e-3;
        best.label = end_face ? SurfaceLabel::kPhantomEndFace : SurfaceLabel::kPhantomSkin;
        best.color = kSkin;
      }
      RawHit& r = raw[static_cast<std::size_t>(v) * W + u];
      if (best.label == SurfaceLabel::kCount) continue;
      const double z = best.t * d.dot(fwd);
      if (z < o.min_range_m || z > o.max_range_m) continue;
      r.t = best.t;
      r.z = z;
      r.normal = best.normal.cast<float>();
      r.label = best.label;
      r.color = best.color;
    }
  });

  // Pass 2: the sensor's errors, from each pixel's own random stream and its neighbours' truth.
  const double cos_cut = std::cos(o.grazing_cut_deg * kPi / 180.0);
  const double onset = o.grazing_onset_deg * kPi / 180.0, cut = o.grazing_cut_deg * kPi / 180.0;
  const Eigen::Vector3d light = cam + R * Eigen::Vector3d(0.03, -0.06, 0.0);  // ring light above the lens
  std::vector<OutPixel> out(npix);
  std::vector<Counters> counters(static_cast<std::size_t>(H));
  parallel_rows(H, threads, [&](int v) {
    Counters& cnt = counters[static_cast<std::size_t>(v)];
    for (int u = 0; u < W; ++u) {
      const std::size_t idx = static_cast<std::size_t>(v) * W + u;
      const RawHit& r = raw[idx];
      if (!r.valid()) {
        ++cnt.misses;
        continue;
      }
      PixelRng rng(o.seed, idx);
      const Eigen::Vector3d d = ray_dir(u, v);
      const double dz = d.dot(fwd);
      double z = r.z;
      SurfaceLabel label = r.label;
      // Flying pixels: a foreground pixel next to a much deeper one takes an intermediate depth.
      double z_bg = -1.0;
      const int nb[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
      for (const auto& k : nb) {
        const int uu = u + k[0], vv = v + k[1];
        if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
        const RawHit& q = raw[static_cast<std::size_t>(vv) * W + uu];
        if (q.valid() && q.z - z > o.edge_jump_m) z_bg = std::max(z_bg, q.z);
      }
      const double u_fly = rng.uniform();
      const double u_out = rng.uniform();
      const double u_drop = rng.uniform();
      const double u_graze = rng.uniform();
      if (z_bg > 0.0 && u_fly < o.flying_pixel_probability) {
        z += (0.15 + 0.7 * rng.uniform()) * (z_bg - z);
        label = SurfaceLabel::kFlyingPixel;
        ++cnt.flying;
      } else if (u_out < o.outlier_probability) {
        z = o.min_range_m + 0.05 + rng.uniform() * std::max(0.0, z - o.min_range_m - 0.05);
        label = SurfaceLabel::kOutlier;
        ++cnt.outliers;
      } else {
        const double cos_t = -d.dot(r.normal.cast<double>());
        if (cos_t <= cos_cut) {
          ++cnt.grazing;
          continue;
        }
        const double theta = std::acos(std::min(1.0, cos_t));
        if (theta > onset) {
          const double s = (theta - onset) / (cut - onset);
          if (u_graze < s * s) {
            ++cnt.grazing;
            continue;
          }
        }
        if (u_drop < o.dropout_probability) {
          ++cnt.random;
          continue;
        }
      }
      z += depth_sigma_m(o, z) * rng.normal();
      const Eigen::Vector3d p = cam + d * (z / dz);
      // Colour: Lambertian from the light near the camera, from the true surface point.
      const Eigen::Vector3d ps = cam + d * r.t;
      const Eigen::Vector3d l = (light - ps).normalized();
      const double shade = 0.32 + 0.68 * std::max(0.0, l.dot(r.normal.cast<double>()));
      OutPixel& op = out[idx];
      for (int k = 0; k < 3; ++k) {
        const double c = r.color[static_cast<std::size_t>(k)] * shade + o.color_noise * rng.normal();
        op.color[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(std::clamp(std::lround(c), 0L, 255L));
      }
      op.point = p.cast<float>();
      op.label = label;
      op.keep = true;
    }
  });

  io::PointCloud cloud;
  std::size_t kept = 0;
  for (const auto& op : out) kept += op.keep ? 1 : 0;
  cloud.points.reserve(kept);
  cloud.colors.reserve(kept);
  if (info) {
    *info = StereoRenderInfo{};
    info->labels.reserve(kept);
    info->pixel.reserve(kept);
  }
  for (std::size_t i = 0; i < npix; ++i) {
    if (!out[i].keep) continue;
    cloud.points.push_back(out[i].point);
    cloud.colors.push_back(out[i].color);
    if (info) {
      info->labels.push_back(out[i].label);
      info->pixel.push_back(static_cast<std::int32_t>(i));
      ++info->label_counts[static_cast<int>(out[i].label)];
    }
  }
  cloud.has_viewpoint = true;
  cloud.viewpoint_position = cam;
  cloud.viewpoint_orientation = Eigen::Quaterniond(R).normalized();
  std::ostringstream c;
  c << "robus simulated stereo camera, frame phantom (RAS, m), " << W << "x" << H << " px, f " << f
    << " px, baseline " << o.baseline_m << " m, disparity sigma " << o.disparity_sigma_px << " px, seed " << o.seed;
  cloud.comment = c.str();
  if (info) {
    info->pixels = npix;
    for (const auto& k : counters) {
      info->misses += k.misses;
      info->dropped_grazing += k.grazing;
      info->dropped_random += k.random;
      info->flying_pixels += k.flying;
      info->outliers += k.outliers;
    }
    info->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return cloud;
}

}  // namespace robus::sim

// ---------------------------------------------------------------------------------------------
// Stereo images (a passive rig): see stereo_camera.h.
namespace robus::sim {
namespace {

// Value noise in 3D: a hashed value per lattice point, smoothly interpolated.
double lattice(std::int64_t x, std::int64_t y, std::int64_t z, std::uint64_t seed) {
  const std::uint64_t h = mix64(seed ^ mix64(static_cast<std::uint64_t>(x) * 0x9e3779b97f4a7c15ULL ^
                                             mix64(static_cast<std::uint64_t>(y) * 0xc2b2ae3d27d4eb4fULL ^
                                                   static_cast<std::uint64_t>(z) * 0x165667b19e3779f9ULL)));
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

double value_noise(const Eigen::Vector3d& p, double cell, std::uint64_t seed) {
  const Eigen::Vector3d q = p / cell;
  const double fx = std::floor(q.x()), fy = std::floor(q.y()), fz = std::floor(q.z());
  auto smooth = [](double t) { return t * t * (3.0 - 2.0 * t); };
  const double tx = smooth(q.x() - fx), ty = smooth(q.y() - fy), tz = smooth(q.z() - fz);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy), iz = static_cast<std::int64_t>(fz);
  double v = 0.0;
  for (int c = 0; c < 8; ++c) {
    const int a = c & 1, b = (c >> 1) & 1, e = (c >> 2) & 1;
    const double w = (a ? tx : 1 - tx) * (b ? ty : 1 - ty) * (e ? tz : 1 - tz);
    v += w * lattice(ix + a, iy + b, iz + e, seed);
  }
  return v;
}

// The first true surface along a ray (the same scene as render_cloud's first pass).
SceneHit first_surface(const Phantom& phantom, const Scene& scene, const StereoCameraOptions& o,
                       const Eigen::Vector3d& cam, const Eigen::Vector3d& d) {
  SceneHit best = scene.intersect(cam, d);
  const double tmax = std::isfinite(best.t) ? best.t : o.max_range_m * 2.0;
  const double half_length = phantom.options().half_length;
  if (const double te = end_face_entry(phantom, cam, d); te < best.t) {
    best.t = te;
    best.normal = Eigen::Vector3d(0.0, 0.0, d.z() > 0.0 ? -1.0 : 1.0);
    best.label = SurfaceLabel::kPhantomEndFace;
    best.color = kSkin;
  } else if (auto h = phantom.raycast(cam, d, tmax); h && h->t < best.t) {
    best.t = h->t;
    best.normal = h->normal;
    const bool end_face = std::abs(h->normal.z()) > 0.999 && std::abs(h->point.z()) > half_length - 1e-3;
    best.label = end_face ? SurfaceLabel::kPhantomEndFace : SurfaceLabel::kPhantomSkin;
    best.color = kSkin;
  }
  return best;
}

}  // namespace

StereoImages render_stereo_images(const Phantom& phantom, const StereoCameraOptions& o, const StereoImageOptions& io_) {
  check_options(o);
  if (!(io_.pixel_noise >= 0.0) || !(io_.texture_scale_m > 0.0)) throw UsageError("stereo images: bad noise or texture scale");
  const int W = o.width, H = o.height;
  const double f = focal_length_px(o), cx = 0.5 * W, cy = 0.5 * H;
  const Eigen::Matrix3d R = camera_rotation(o);
  const Scene scene = build_scene(o);
  StereoImages out;
  out.K << f, 0, cx, 0, f, cy, 0, 0, 1;
  out.left_to_phantom.linear() = R;
  out.left_to_phantom.translation() = o.position;
  out.baseline_m = o.baseline_m;
  out.k1 = io_.k1;
  out.k2 = io_.k2;
  // The undistorted normalised coordinates of every (distorted) pixel centre.
  std::vector<cv::Point2f> pix(static_cast<std::size_t>(W) * H), und;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) pix[static_cast<std::size_t>(v) * W + u] = cv::Point2f(u + 0.5f, v + 0.5f);
  const cv::Mat Kcv = (cv::Mat_<double>(3, 3) << f, 0, cx, 0, f, cy, 0, 0, 1);
  const cv::Mat Dcv = (cv::Mat_<double>(1, 5) << io_.k1, io_.k2, 0, 0, 0);
  cv::undistortPoints(pix, und, Kcv, Dcv, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-9));
  const Eigen::Vector3d light = o.position + R * Eigen::Vector3d(0.0, -0.25, 0.0);  // a lamp above the rig
  const std::uint64_t noise_seed = io_.noise_seed != 0 ? io_.noise_seed : o.seed;
  const int threads = std::min(resolve_threads(o.threads), 64);
  for (int cam_index = 0; cam_index < 2; ++cam_index) {
    const Eigen::Vector3d cam = o.position + (cam_index == 0 ? 0.0 : o.baseline_m) * R.col(0);
    cv::Mat img(H, W, CV_8UC3);
    parallel_rows(H, threads, [&](int v) {
      for (int u = 0; u < W; ++u) {
        const std::size_t idx = static_cast<std::size_t>(v) * W + u;
        const Eigen::Vector3d d = (R * Eigen::Vector3d(und[idx].x, und[idx].y, 1.0)).normalized();
        const SceneHit hit = first_surface(phantom, scene, o, cam, d);
        PixelRng rng(noise_seed * 2 + static_cast<std::uint64_t>(cam_index) + 0x5151, idx);
        Rgb c{20, 20, 24};  // nothing within range: a dark room
        if (std::isfinite(hit.t)) {
          const Eigen::Vector3d p = cam + hit.t * d;
          const double tex = 0.5 * value_noise(p, io_.texture_scale_m, o.seed) +
                             0.3 * value_noise(p, 2.5 * io_.texture_scale_m, o.seed + 1) +
                             0.2 * value_noise(p, 7.0 * io_.texture_scale_m, o.seed + 2);
          const double shade = 0.35 + 0.65 * std::max(0.0, (light - p).normalized().dot(hit.normal));
          for (int k = 0; k < 3; ++k) c[static_cast<std::size_t>(k)] = hit.color[static_cast<std::size_t>(k)] * shade * (0.35 + 0.9 * tex);
        }
        cv::Vec3b& px = img.at<cv::Vec3b>(v, u);
        for (int k = 0; k < 3; ++k) {
          const double val = c[static_cast<std::size_t>(k)] + io_.pixel_noise * rng.normal();
          px[2 - k] = static_cast<std::uint8_t>(std::clamp(std::lround(val), 0L, 255L));  // BGR
        }
      }
    });
    (cam_index == 0 ? out.left : out.right) = img;
  }
  return out;
}

nlohmann::json stereo_rig_json(const StereoImages& rig, int width, int height) {
  auto mat = [](const Eigen::MatrixXd& m) {
    auto rows = nlohmann::json::array();
    for (int r = 0; r < m.rows(); ++r) {
      auto row = nlohmann::json::array();
      for (int c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
      rows.push_back(row);
    }
    return rows;
  };
  const nlohmann::json cam{{"camera_matrix", mat(rig.K)}, {"distortion", {rig.k1, rig.k2, 0.0, 0.0, 0.0}}};
  nlohmann::json j;
  j["format"] = "robus-stereo-rig";
  j["image_size"] = {width, height};
  j["left"] = cam;
  j["right"] = cam;
  j["R"] = mat(Eigen::Matrix3d::Identity());
  j["T_m"] = {-rig.baseline_m, 0.0, 0.0};
  j["baseline_m"] = rig.baseline_m;
  j["left_camera_to_phantom"] = mat(rig.left_to_phantom.matrix());
  return j;
}

StereoCloudError stereo_cloud_error(const Phantom& phantom, const io::PointCloud& cloud,
                                    const Eigen::Isometry3d& left_to_phantom, const StereoCameraOptions& o) {
  const Scene scene = build_scene(o);
  const Eigen::Vector3d cam = left_to_phantom.translation();
  StereoCloudError e;
  std::vector<double> err;
  for (const auto& pf : cloud.points) {
    ++e.points;
    const Eigen::Vector3d p = pf.cast<double>();
    const double range = p.norm();
    if (!(range > 0.0)) continue;
    const Eigen::Vector3d d = left_to_phantom.linear() * (p / range);
    const SceneHit hit = first_surface(phantom, scene, o, cam, d);
    if (!std::isfinite(hit.t)) {
      ++e.no_surface;
      continue;
    }
    if (hit.label != SurfaceLabel::kPhantomSkin) {
      ++e.on_other;
      continue;
    }
    ++e.on_skin;
    err.push_back(range - hit.t);
  }
  if (err.empty()) return e;
  std::vector<double> a(err.size());
  double sum = 0.0, sum_abs = 0.0;
  for (std::size_t i = 0; i < err.size(); ++i) {
    a[i] = std::abs(err[i]);
    sum += err[i];
    sum_abs += a[i];
  }
  std::sort(a.begin(), a.end());
  std::size_t gross = 0;
  for (double v : a) gross += v > e.gross_m;
  e.gross_fraction = static_cast<double>(gross) / a.size();
  std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
  e.median_signed_m = err[err.size() / 2];
  e.mean_abs_m = sum_abs / a.size();
  e.mean_signed_m = sum / a.size();
  e.median_abs_m = a[a.size() / 2];
  e.p95_abs_m = a[std::min(a.size() - 1, a.size() * 95 / 100)];
  e.max_abs_m = a.back();
  return e;
}

}  // namespace robus::sim

namespace robus::sim {

namespace {

struct BoardRaster {
  int W = 0, H = 0, S = 4;
  cv::Mat K, D;
  std::vector<cv::Point2f> und;  // undistorted normalised coordinates of the S x S samples of every pixel
};

BoardRaster board_raster(const StereoCameraOptions& o, const StereoImageOptions& io_) {
  BoardRaster r;
  r.W = o.width;
  r.H = o.height;
  const double f = focal_length_px(o), cx = 0.5 * r.W, cy = 0.5 * r.H;
  r.K = (cv::Mat_<double>(3, 3) << f, 0, cx, 0, f, cy, 0, 0, 1);
  r.D = (cv::Mat_<double>(1, 5) << io_.k1, io_.k2, 0, 0, 0);
  const int S = r.S;
  std::vector<cv::Point2f> sub(static_cast<std::size_t>(r.W) * r.H * S * S);
  for (int v = 0; v < r.H; ++v)
    for (int u = 0; u < r.W; ++u)
      for (int a = 0; a < S; ++a)
        for (int b = 0; b < S; ++b)
          sub[((static_cast<std::size_t>(v) * r.W + u) * S + a) * S + b] = cv::Point2f(u + (b + 0.5f) / S, v + (a + 0.5f) / S);
  cv::undistortPoints(sub, r.und, r.K, r.D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-9));
  return r;
}

// One camera's image of the board at `board_to_cam` (the camera at its own origin).
cv::Mat board_image(const BoardRaster& r, const Eigen::Isometry3d& T, int cols, int rows, double square_m,
                    double noise, std::uint64_t stream) {
  const int W = r.W, H = r.H, S = r.S;
  cv::Mat img(H, W, CV_8UC1);
  const Eigen::Vector3d n = T.linear().col(2);
  const double plane_d = n.dot(T.translation());
  const Eigen::Isometry3d Ti = T.inverse();
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      double acc = 0.0;
      for (int s = 0; s < S * S; ++s) {
        const cv::Point2f& q = r.und[(static_cast<std::size_t>(v) * W + u) * S * S + s];
        const Eigen::Vector3d d(q.x, q.y, 1.0);
        const double dn = n.dot(d);
        double val = 55.0;  // the room behind
        if (std::abs(dn) > 1e-9 && plane_d / dn > 0.0) {
          const Eigen::Vector3d local = Ti * (d * (plane_d / dn));
          const double gx = local.x() / square_m, gy = local.y() / square_m;
          if (gx >= -2.0 && gx <= cols + 1.0 && gy >= -2.0 && gy <= rows + 1.0) {
            val = 225.0;  // the white margin
            if (gx >= -1.0 && gx < cols && gy >= -1.0 && gy < rows) {
              const auto ix = static_cast<long>(std::floor(gx)), iy = static_cast<long>(std::floor(gy));
              if (((ix + iy) & 1L) == 0) val = 30.0;
            }
          }
        }
        acc += val;
      }
      PixelRng rng(stream, static_cast<std::uint64_t>(v) * W + u);
      const double g = acc / (S * S) + noise * rng.normal();
      img.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(std::clamp(std::lround(g), 0L, 255L));
    }
  return img;
}

bool board_in_view(const BoardRaster& r, const Eigen::Isometry3d& T, int cols, int rows, double square_m) {
  if (std::abs(T.linear().col(2).z()) < 0.5 || T.translation().z() <= 0.05) return false;
  std::vector<cv::Point3f> outline;
  const double bw = (cols - 1) * square_m, bh = (rows - 1) * square_m;
  for (double bx : {-square_m, bw + square_m})
    for (double by : {-square_m, bh + square_m}) {
      const Eigen::Vector3d p = T * Eigen::Vector3d(bx, by, 0.0);
      if (p.z() <= 0.05) return false;
      outline.emplace_back(float(p.x()), float(p.y()), float(p.z()));
    }
  std::vector<cv::Point2f> proj;
  cv::projectPoints(outline, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), r.K, r.D, proj);
  for (const auto& q : proj)
    if (!(q.x > 10 && q.y > 10 && q.x < r.W - 10 && q.y < r.H - 10)) return false;
  return true;
}

}  // namespace

std::vector<BoardView> render_board_views(const StereoCameraOptions& o, const StereoImageOptions& io_, int cols,
                                          int rows, double square_m, int count) {
  check_options(o);
  if (cols < 2 || rows < 2 || !(square_m > 0.0) || count < 1 || count > 200)
    throw UsageError("board: need cols, rows >= 2, square > 0 and 1..200 views");
  const BoardRaster raster = board_raster(o, io_);
  const double bw = (cols - 1) * square_m, bh = (rows - 1) * square_m;  // inner-corner extent
  std::vector<BoardView> views;
  PixelRng pose_rng(o.seed ^ 0xb0a4dULL, 0);
  int attempts = 0;
  while (static_cast<int>(views.size()) < count) {
    if (++attempts > 100 * count) throw RuntimeFailure("board: no pose keeps the board inside both views");
    // A pose: centre on the axis between the cameras, at a random depth, tilted, turned.
    const double depth = 0.30 + 0.35 * pose_rng.uniform();
    const double ax = (pose_rng.uniform() - 0.5) * 1.2, ay = (pose_rng.uniform() - 0.5) * 1.2;
    const double az = (pose_rng.uniform() - 0.5) * 0.6;
    const Eigen::Matrix3d Rb = (Eigen::AngleAxisd(az, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX()) *
                                Eigen::AngleAxisd(ay, Eigen::Vector3d::UnitY())).toRotationMatrix();
    const Eigen::Vector3d centre(0.5 * o.baseline_m + (pose_rng.uniform() - 0.5) * 0.3 * depth,
                                 (pose_rng.uniform() - 0.5) * 0.25 * depth, depth);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Rb;
    T.translation() = centre - Rb * Eigen::Vector3d(0.5 * bw, 0.5 * bh, 0.0);
    Eigen::Isometry3d T_right = T;
    T_right.translation().x() -= o.baseline_m;  // the right camera sits +baseline along the left's x
    if (!board_in_view(raster, T, cols, rows, square_m) || !board_in_view(raster, T_right, cols, rows, square_m)) continue;
    BoardView view;
    view.board_to_left = T;
    const std::uint64_t k = views.size();
    view.left = board_image(raster, T, cols, rows, square_m, io_.pixel_noise, o.seed * 31 + k * 2 + 7);
    view.right = board_image(raster, T_right, cols, rows, square_m, io_.pixel_noise, o.seed * 31 + k * 2 + 8);
    views.push_back(std::move(view));
  }
  return views;
}

std::vector<cv::Mat> render_board_images(const StereoCameraOptions& o, const StereoImageOptions& io_, int cols,
                                         int rows, double square_m, const std::vector<Eigen::Isometry3d>& board_to_camera) {
  check_options(o);
  const BoardRaster raster = board_raster(o, io_);
  std::vector<cv::Mat> out;
  for (std::size_t k = 0; k < board_to_camera.size(); ++k)
    out.push_back(board_image(raster, board_to_camera[k], cols, rows, square_m, io_.pixel_noise, o.seed * 131 + k));
  return out;
}

}  // namespace robus::sim

namespace robus::sim {

HandEyeViews render_hand_eye_views(const StereoCameraOptions& o, const StereoImageOptions& io_, bool eye_in_hand,
                                   int cols, int rows, double square_m, int count) {
  check_options(o);
  if (cols < 2 || rows < 2 || !(square_m > 0.0) || count < 3 || count > 200)
    throw UsageError("hand-eye views: need cols, rows >= 2, square > 0 and 3..200 views");
  HandEyeViews out;
  HandEyeTruth& t = out.truth;
  t.eye_in_hand = eye_in_hand;
  // The camera 9 cm along the flange's z and 4 cm to its side, turned a little (a wrist mount).
  t.camera_to_gripper.linear() = (Eigen::AngleAxisd(0.12, Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX())).toRotationMatrix();
  t.camera_to_gripper.translation() = Eigen::Vector3d(0.04, -0.02, 0.09);
  // The board on the table in front of the robot, 0.55 m out, printed side up (its z down into the table).
  t.board_to_base.linear() = Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()).toRotationMatrix();
  t.board_to_base.translation() = Eigen::Vector3d(0.55, -0.1, 0.0);
  // The fixed camera above the bench, looking down at the workspace; the board plate on the flange.
  t.camera_to_base.linear() = (Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY())).toRotationMatrix();
  t.camera_to_base.translation() = Eigen::Vector3d(0.5, 0.0, 1.1);
  t.board_to_gripper.linear() = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.board_to_gripper.translation() = Eigen::Vector3d(-0.1, -0.07, 0.03);

  const double bw = (cols - 1) * square_m, bh = (rows - 1) * square_m;
  PixelRng rng(o.seed ^ 0x4a4deULL, 0);
  std::vector<Eigen::Isometry3d> board_to_cam;
  int attempts = 0;
  StereoImageOptions no_noise = io_;
  while (static_cast<int>(board_to_cam.size()) < count) {
    if (++attempts > 200 * count) throw RuntimeFailure("hand-eye views: no pose keeps the board in view");
    const double depth = 0.30 + 0.30 * rng.uniform();
    const Eigen::Matrix3d Rb = (Eigen::AngleAxisd((rng.uniform() - 0.5) * 1.2, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd((rng.uniform() - 0.5) * 1.0, Eigen::Vector3d::UnitX()) *
                                Eigen::AngleAxisd((rng.uniform() - 0.5) * 1.0, Eigen::Vector3d::UnitY())).toRotationMatrix();
    const Eigen::Vector3d centre((rng.uniform() - 0.5) * 0.2 * depth, (rng.uniform() - 0.5) * 0.15 * depth, depth);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Rb;
    T.translation() = centre - Rb * Eigen::Vector3d(0.5 * bw, 0.5 * bh, 0.0);
    // In view (the same test as the stereo boards, with the left camera only).
    std::vector<cv::Point3f> outline;
    for (double bx : {-square_m, bw + square_m})
      for (double by : {-square_m, bh + square_m}) {
        const Eigen::Vector3d p = T * Eigen::Vector3d(bx, by, 0.0);
        outline.emplace_back(float(p.x()), float(p.y()), float(p.z()));
      }
    const double f = focal_length_px(o);
    const cv::Mat K = (cv::Mat_<double>(3, 3) << f, 0, 0.5 * o.width, 0, f, 0.5 * o.height, 0, 0, 1);
    const cv::Mat D = (cv::Mat_<double>(1, 5) << io_.k1, io_.k2, 0, 0, 0);
    std::vector<cv::Point2f> proj;
    cv::projectPoints(outline, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, proj);
    bool inside = std::abs(Rb.col(2).z()) > 0.5;
    for (const auto& q : proj) inside = inside && q.x > 10 && q.y > 10 && q.x < o.width - 10 && q.y < o.height - 10;
    if (!inside) continue;
    board_to_cam.push_back(T);
    if (eye_in_hand)  // camera_to_base = board_to_base * T^-1; gripper = camera_to_base * camera_to_gripper^-1
      out.gripper_to_base.push_back(t.board_to_base * T.inverse() * t.camera_to_gripper.inverse());
    else  // board_to_base = camera_to_base * T; gripper = board_to_base * board_to_gripper^-1
      out.gripper_to_base.push_back(t.camera_to_base * T * t.board_to_gripper.inverse());
  }
  out.images = render_board_images(o, no_noise, cols, rows, square_m, board_to_cam);
  return out;
}

}  // namespace robus::sim

namespace robus::sim {

Eigen::Isometry3d camera_to_phantom(const StereoCameraOptions& o) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = camera_rotation(o);
  T.translation() = o.position;
  return T;
}

Eigen::Isometry3d EyeToHandSetup::default_board_to_gripper(int cols, int rows, double square_m) {
  // Board x along the flange's -y, y along its -z, z (into the board) along its x.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = -Eigen::Vector3d::UnitY();
  T.linear().col(1) = -Eigen::Vector3d::UnitZ();
  T.linear().col(2) = Eigen::Vector3d::UnitX();
  const double bw = (cols - 1) * square_m, bh = (rows - 1) * square_m;
  const Eigen::Vector3d centre(-0.06, 0.0, 0.08);
  T.translation() = centre - T.linear() * Eigen::Vector3d(0.5 * bw, 0.5 * bh, 0.0);
  return T;
}

HandEyeViews render_eye_to_hand_views(const StereoCameraOptions& o, const StereoImageOptions& io_,
                                      const EyeToHandSetup& setup, int cols, int rows, double square_m, int count) {
  check_options(o);
  if (cols < 2 || rows < 2 || !(square_m > 0.0) || count < 3 || count > 200)
    throw UsageError("hand-eye views: need cols, rows >= 2, square > 0 and 3..200 views");
  if (!(setup.min_depth_m > 0.05) || !(setup.max_depth_m >= setup.min_depth_m))
    throw UsageError("hand-eye views: need 0.05 m < min depth <= max depth");
  HandEyeViews out;
  out.truth.eye_in_hand = false;
  out.truth.camera_to_base = setup.camera_to_base;
  out.truth.board_to_gripper = setup.board_to_gripper;
  const BoardRaster raster = board_raster(o, io_);
  const double bw = (cols - 1) * square_m, bh = (rows - 1) * square_m;
  PixelRng rng(o.seed ^ 0xe7e2aULL, 0);
  std::vector<Eigen::Isometry3d> board_to_cam;
  int attempts = 0;
  while (static_cast<int>(board_to_cam.size()) < count) {
    if (++attempts > 500 * count)
      throw RuntimeFailure("hand-eye views: after " + std::to_string(attempts - 1) + " draws only " +
                           std::to_string(board_to_cam.size()) + " board poses in view are reachable by the arm");
    const double depth = setup.min_depth_m + (setup.max_depth_m - setup.min_depth_m) * rng.uniform();
    const Eigen::Matrix3d Rb = (Eigen::AngleAxisd((rng.uniform() - 0.5) * 0.6, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd((rng.uniform() - 0.5) * 1.0, Eigen::Vector3d::UnitX()) *
                                Eigen::AngleAxisd((rng.uniform() - 0.5) * 1.0, Eigen::Vector3d::UnitY())).toRotationMatrix();
    const Eigen::Vector3d centre((rng.uniform() - 0.5) * 0.3 * depth, (rng.uniform() - 0.5) * 0.2 * depth, depth);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Rb;
    T.translation() = centre - Rb * Eigen::Vector3d(0.5 * bw, 0.5 * bh, 0.0);
    if (!board_in_view(raster, T, cols, rows, square_m)) continue;
    const Eigen::Isometry3d board_to_base = setup.camera_to_base * T;
    const Eigen::Isometry3d gripper_to_base = board_to_base * setup.board_to_gripper.inverse();
    if (setup.accept && !setup.accept(gripper_to_base, board_to_base)) continue;
    board_to_cam.push_back(T);
    out.gripper_to_base.push_back(gripper_to_base);
  }
  out.images = render_board_images(o, io_, cols, rows, square_m, board_to_cam);
  return out;
}

}  // namespace robus::sim
