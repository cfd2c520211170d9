#include "sim/bmode.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace robus::sim {
namespace {

constexpr int kTissues = static_cast<int>(Tissue::kCount);
constexpr int kGaussBits = 12;
constexpr std::uint32_t kGaussMask = (1u << kGaussBits) - 1u;
// Lattice hashing: odd multipliers per axis, then a 32-bit avalanche finaliser.
constexpr std::uint32_t kPx = 0x8da6b343u, kPy = 0xd8163841u, kPz = 0xcb1ab31fu;
constexpr float kInvRayleighMean = 0.79788456f;  // 1 / sqrt(pi / 2)

inline std::uint32_t avalanche(std::uint32_t h) {
  h ^= h >> 16;
  h *= 0x85ebca6bu;
  h ^= h >> 13;
  h *= 0xc2b2ae35u;
  h ^= h >> 16;
  return h;
}

inline std::uint64_t splitmix(std::uint64_t& s) {
  std::uint64_t z = (s += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

inline std::uint32_t fold(std::uint64_t v) {
  return avalanche(static_cast<std::uint32_t>(v) ^ avalanche(static_cast<std::uint32_t>(v >> 32) + 0x68e31da4u));
}

}  // namespace

double ProbeGeometry::face_width_m() const { return 2.0 * radius_m * std::sin(0.5 * fov_rad); }

ProbeImageCalibration probe_image_calibration(const ProbeGeometry& g) {
  // Isotropic pixels, the fan centred horizontally, top row at the fan top.
  const double R = g.radius_m, D = g.depth_m, half = 0.5 * g.fov_rad;
  const double fan_w = 2.0 * (R + D) * std::sin(half);
  const double z_top = R * (1.0 - std::cos(half));  // outer elements
  const double fan_h = z_top + D;                    // down to the tip of the centre beam
  ProbeImageCalibration c;
  c.spacing_m = std::max(fan_w / (g.width_px - 1), fan_h / (g.height_px - 1));
  const double x0 = -0.5 * (g.width_px - 1) * c.spacing_m;
  c.image_to_probe.setZero();
  c.image_to_probe(0, 0) = 1.0;   // image x -> +x_p
  c.image_to_probe(2, 1) = -1.0;  // image y -> -z_p
  c.image_to_probe(1, 2) = 1.0;   // image normal -> +y_p
  c.image_to_probe(0, 3) = x0;
  c.image_to_probe(2, 3) = z_top;
  c.image_to_probe(3, 3) = 1.0;
  return c;
}

BModeSimulator::BModeSimulator(const Phantom& phantom, const ProbeGeometry& geometry,
                               std::uint64_t seed, const BModeParameters& params)
    : phantom_(phantom), g_(geometry), p_(params), seed_(seed) {
  if (g_.radius_m <= 0.0 || g_.depth_m <= 0.0 || g_.fov_rad <= 0.0 || g_.fov_rad >= 3.14159 ||
      g_.width_px < 2 || g_.height_px < 2 || g_.beams < 2 || g_.samples_per_beam < 2 ||
      g_.frequency_mhz <= 0.0 || p_.dynamic_range_db <= 0.0 || p_.gray_map_gamma <= 0.0)
    throw std::invalid_argument("BModeSimulator: invalid probe geometry or parameters");

  const int nb = g_.beams, ns = g_.samples_per_beam, W = g_.width_px, H = g_.height_px;
  const double R = g_.radius_m, D = g_.depth_m, half = 0.5 * g_.fov_rad;
  dr_ = D / (ns - 1);

  // Beams: element positions and directions in the probe frame.
  element_probe_.resize(static_cast<std::size_t>(nb));
  direction_probe_.resize(static_cast<std::size_t>(nb));
  for (int j = 0; j < nb; ++j) {
    const double th = -half + g_.fov_rad * j / (nb - 1);
    const Eigen::Vector3d d(std::sin(th), 0.0, -std::cos(th));
    direction_probe_[static_cast<std::size_t>(j)] = d;
    element_probe_[static_cast<std::size_t>(j)] = Eigen::Vector3d(0.0, 0.0, R) + R * d;
  }

  const ProbeImageCalibration calibration = probe_image_calibration(g_);
  spacing_ = calibration.spacing_m;
  image_to_probe_ = calibration.image_to_probe;
  const double x0 = image_to_probe_(0, 3), z_top = image_to_probe_(2, 3);

  // Scan-conversion table: each pixel centre to (beam angle, radius from the apex).
  fan_mask_ = cv::Mat::zeros(H, W, CV_8UC1);
  lut_.clear();
  for (int row = 0; row < H; ++row) {
    for (int col = 0; col < W; ++col) {
      const double x = x0 + col * spacing_, z = z_top - row * spacing_;
      const double dx = x, dz = z - R;  // from the apex
      const double r = std::hypot(dx, dz), th = std::atan2(dx, -dz);
      if (std::abs(th) > half + 1e-12 || r < R - 1e-12 || r > R + D + 1e-12) continue;
      const double fb = std::clamp((th + half) / g_.fov_rad * (nb - 1), 0.0, nb - 1.0);
      const double fs = std::clamp((r - R) / dr_, 0.0, ns - 1.0);
      const int b0 = std::min(static_cast<int>(fb), nb - 2), s0 = std::min(static_cast<int>(fs), ns - 2);
      LutEntry e;
      e.pixel = static_cast<std::uint32_t>(row * W + col);
      e.index = static_cast<std::uint32_t>(b0 * ns + s0);
      e.wb = static_cast<float>(fb - b0);
      e.ws = static_cast<float>(fs - s0);
      lut_.push_back(e);
      fan_mask_.at<std::uint8_t>(row, col) = 255;
    }
  }

  // Fixed TGC: two-way gain 2 * slope * f * distance (dB), as an amplitude factor.
  tgc_.resize(static_cast<std::size_t>(ns));
  for (int i = 0; i < ns; ++i) {
    const double db = 2.0 * p_.tgc_db_per_cm_mhz * g_.frequency_mhz * (i * dr_ * 100.0);
    tgc_[static_cast<std::size_t>(i)] = static_cast<float>(std::pow(10.0, db / 20.0));
  }

  // Per-tissue tables.
  for (int t = 0; t < kTissues; ++t) {
    const TissueProperties& tp = Phantom::properties(static_cast<Tissue>(t));
    echo_[t] = tp.echogenicity;
    const double db = 2.0 * tp.attenuation * g_.frequency_mhz * (dr_ * 100.0);  // two-way, per sample
    step_[t] = static_cast<float>(std::pow(10.0, -db / 20.0));
    inv_scale_[t] = static_cast<float>(1.0 / std::max(1e-5, static_cast<double>(tp.speckle_scale_m)));
    bone_[t] = tp.bone;
  }

  // Gaussian lattice values for the speckle and the noise, from the seed.
  gauss_.resize(1u << kGaussBits);
  std::uint64_t s = seed ^ 0x5eed5eed5eedull;
  for (std::size_t i = 0; i < gauss_.size(); i += 2) {
    const double u1 = (static_cast<double>(splitmix(s) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
    const double u2 = (static_cast<double>(splitmix(s) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
    const double m = std::sqrt(-2.0 * std::log(u1)), a = 2.0 * 3.14159265358979323846 * u2;
    gauss_[i] = static_cast<float>(m * std::cos(a));
    gauss_[i + 1] = static_cast<float>(m * std::sin(a));
  }

  // System PSF: Gaussian weights normalised to unit energy, so that uncorrelated speckle
  // keeps its mean amplitude while coherent echoes (borders, bone, targets) gain a little.
  lateral_w_.assign(static_cast<std::size_t>(2 * kLateralTaps + 1) * ns, 0.0f);
  const double dth = g_.fov_rad / (nb - 1);
  for (int i = 0; i < ns; ++i) {
    const double sb = std::clamp(p_.psf_lateral_m / ((R + i * dr_) * dth), 0.05, 0.5 * kLateralTaps);
    double e2 = 0.0;
    for (int k = -kLateralTaps; k <= kLateralTaps; ++k) e2 += std::exp(-k * k / (sb * sb));
    for (int k = -kLateralTaps; k <= kLateralTaps; ++k)
      lateral_w_[static_cast<std::size_t>(k + kLateralTaps) * ns + i] =
          static_cast<float>(std::exp(-0.5 * k * k / (sb * sb)) / std::sqrt(e2));
  }
  {
    const double sa = std::max(0.05, p_.psf_axial_m / dr_);
    double e2 = 0.0;
    for (int k = -kAxialTaps; k <= kAxialTaps; ++k) e2 += std::exp(-k * k / (sa * sa));
    for (int k = -kAxialTaps; k <= kAxialTaps; ++k)
      axial_w_[k + kAxialTaps] = static_cast<float>(std::exp(-0.5 * k * k / (sa * sa)) / std::sqrt(e2));
  }

  gray_map_.resize(4096);
  for (int k = 0; k < 4096; ++k)
    gray_map_[static_cast<std::size_t>(k)] = static_cast<float>(255.0 * std::pow(k / 4095.0, p_.gray_map_gamma));

  const std::size_t n_all = static_cast<std::size_t>(nb) * static_cast<std::size_t>(ns);
  re_.assign(n_all, 0.0f);
  im_.assign(n_all, 0.0f);
  gray_.assign(n_all, 0.0f);
  inten_.assign(n_all, 0.0f);
  contact_.assign(static_cast<std::size_t>(nb), 0);
  tissue_.assign(static_cast<std::size_t>(ns), 0);
  extra_.assign(static_cast<std::size_t>(ns), 0.0f);
  tre_.assign(static_cast<std::size_t>(ns), 0.0f);
  tim_.assign(static_cast<std::size_t>(ns), 0.0f);
}

void BModeSimulator::set_point_targets(const std::vector<Eigen::Vector3d>& targets, double amplitude) {
  targets_ = targets;
  target_amplitude_ = amplitude;
}

bool BModeSimulator::element_in_contact(const Eigen::Vector3d& e) const {
  if (!phantom_.in_footprint(e.x(), e.z())) return false;
  if (e.y() < 0.0) return false;  // below the table top
  return e.y() <= phantom_.skin_height(e.x(), e.z()) + g_.contact_tolerance_m;
}

double BModeSimulator::contact_fraction(const Eigen::Isometry3d& pose) const {
  int n = 0;
  for (const auto& e : element_probe_) n += element_in_contact(pose * e) ? 1 : 0;
  return static_cast<double>(n) / static_cast<double>(element_probe_.size());
}

// Speckle: a complex Gaussian scatterer field, each component trilinear value noise on a
// lattice of the tissue's speckle scale, renormalised by the interpolation weights so that it
// has unit variance everywhere (its amplitude is Rayleigh distributed with no lattice
// artefacts in the statistics), scaled to unit mean amplitude. Deterministic in (seed,
// tissue, phantom-frame position).
void BModeSimulator::speckle(const Eigen::Vector3d& p, int tissue, float& re, float& im) const {
  const double s = inv_scale_[tissue];
  const double x = p.x() * s, y = p.y() * s, z = p.z() * s;
  const double fx0 = std::floor(x), fy0 = std::floor(y), fz0 = std::floor(z);
  const float fx = static_cast<float>(x - fx0), fy = static_cast<float>(y - fy0), fz = static_cast<float>(z - fz0);
  const std::uint32_t salt = (static_cast<std::uint32_t>(seed_) * 0x9e3779b9u) ^
                             static_cast<std::uint32_t>(seed_ >> 32) ^ (static_cast<std::uint32_t>(tissue) * 0x632be5abu);
  const std::uint32_t base = static_cast<std::uint32_t>(static_cast<std::int32_t>(fx0)) * kPx +
                             static_cast<std::uint32_t>(static_cast<std::int32_t>(fy0)) * kPy +
                             static_cast<std::uint32_t>(static_cast<std::int32_t>(fz0)) * kPz + salt;
  const float wx[2] = {1.0f - fx, fx}, wy[2] = {1.0f - fy, fy}, wz[2] = {1.0f - fz, fz};
  float I = 0.0f, Q = 0.0f;
  for (int c = 0; c < 8; ++c) {
    const int cx = c & 1, cy = (c >> 1) & 1, cz = c >> 2;
    const std::uint32_t h = avalanche(base + (cx ? kPx : 0u) + (cy ? kPy : 0u) + (cz ? kPz : 0u));
    const float w = wx[cx] * wy[cy] * wz[cz];
    I += w * gauss_[h & kGaussMask];
    Q += w * gauss_[(h >> kGaussBits) & kGaussMask];
  }
  const float norm = (wx[0] * wx[0] + wx[1] * wx[1]) * (wy[0] * wy[0] + wy[1] * wy[1]) *
                     (wz[0] * wz[0] + wz[1] * wz[1]);
  const float k = kInvRayleighMean / std::sqrt(norm);
  re = I * k;
  im = Q * k;
}

bool BModeSimulator::form_beam(int j, const Eigen::Isometry3d& pose) {
  const int ns = g_.samples_per_beam;
  float* re = re_.data() + static_cast<std::size_t>(j) * ns;
  float* im = im_.data() + static_cast<std::size_t>(j) * ns;
  const Eigen::Vector3d e = pose * element_probe_[static_cast<std::size_t>(j)];
  const Eigen::Vector3d d = pose.linear() * direction_probe_[static_cast<std::size_t>(j)];
  if (!element_in_contact(e)) {
    std::fill(re, re + ns, 0.0f);
    std::fill(im, im + ns, 0.0f);
    return false;
  }

  // Depth below the skin along the beam, to first order from the entry at the element:
  // depth(t) = depth(element) + t * cos(angle between the beam and the inward skin normal).
  const double S = phantom_.skin_height(e.x(), e.z());
  const Eigen::Vector3d n = phantom_.skin_normal(e.x(), e.z());
  const double d_e = (S - e.y()) * n.y();
  const double cosa = std::max(0.05, -d.dot(n));
  const double D = g_.depth_m;

  // Where the beam leaves the body (flank, table, end face): nothing returns from beyond.
  int i_exit = ns;
  const double t_lo = d_e > 0.0 ? 0.0 : -d_e / cosa + 1e-5;
  if (t_lo >= D) {
    i_exit = 0;
  } else if (!phantom_.inside_body(e + D * d)) {
    if (!phantom_.inside_body(e + t_lo * d)) {
      i_exit = 0;
    } else {
      double a = t_lo, b = D;
      for (int k = 0; k < 16; ++k) {
        const double m = 0.5 * (a + b);
        (phantom_.inside_body(e + m * d) ? a : b) = m;
      }
      i_exit = std::min(ns, static_cast<int>(std::ceil(b / dr_)));
    }
  }

  // Tissue along the beam: every kCoarse-th sample, refined wherever two coarse samples differ.
  std::uint8_t* tis = tissue_.data();
  auto eval = [&](int i) -> std::uint8_t {
    if (i >= i_exit) return 0;
    const double t = i * dr_, depth = d_e + t * cosa;
    if (depth <= 0.0) return 0;
    return static_cast<std::uint8_t>(phantom_.tissue_at_depth(e + t * d, depth));
  };
  constexpr int kCoarse = 4;
  tis[0] = eval(0);
  for (int i0 = 0; i0 < ns - 1;) {
    const int i1 = std::min(i0 + kCoarse, ns - 1);
    tis[i1] = eval(i1);
    if (tis[i1] == tis[i0]) {
      for (int i = i0 + 1; i < i1; ++i) tis[i] = tis[i0];
    } else {
      for (int i = i0 + 1; i < i1; ++i) tis[i] = eval(i);
    }
    i0 = i1;
  }

  // Point targets: a compact echo at each target's projection on this beam (the system PSF
  // is applied afterwards), weighted by the in-plane and elevation distance from the beam.
  const bool targets = !targets_.empty();
  if (targets) {
    std::fill(extra_.begin(), extra_.end(), 0.0f);
    const Eigen::Vector3d apex = pose * Eigen::Vector3d(0.0, 0.0, g_.radius_m);
    const Eigen::Vector3d bw = pose.linear().col(1);
    const double dth = g_.fov_rad / (g_.beams - 1);
    for (const auto& tg : targets_) {
      const Eigen::Vector3d q = tg - apex;
      const double along = q.dot(d), elev = q.dot(bw);
      if (along <= 0.0) continue;
      const double lat2 = std::max(0.0, (q - along * d).squaredNorm() - elev * elev);
      const double sl = 0.6 * along * dth, sa = 0.6 * dr_;
      const double g = target_amplitude_ * std::exp(-0.5 * lat2 / (sl * sl) -
                                                    0.5 * elev * elev / (p_.psf_elevation_m * p_.psf_elevation_m));
      if (g < 1e-3) continue;
      const double s = (along - g_.radius_m) / dr_;
      const int i0 = std::max(0, static_cast<int>(std::floor(s - 3.0))), i1 = std::min(ns - 1, static_cast<int>(std::ceil(s + 3.0)));
      for (int i = i0; i <= i1; ++i) {
        const double u = (i - s) * dr_ / sa;
        extra_[static_cast<std::size_t>(i)] += static_cast<float>(g * std::exp(-0.5 * u * u));
      }
    }
  }

  // March: backscatter, border echoes, bone, attenuation and TGC.
  const float spec_gain = static_cast<float>(p_.specular_gain);
  const float bone_refl = static_cast<float>(p_.bone_reflection);
  const float bone_trans = static_cast<float>(std::pow(10.0, p_.bone_transmission_db / 20.0));
  float T = 1.0f, pending = 0.0f, gain_before = 0.0f;
  int prev = 0;  // the probe face couples like gel: the first tissue gives a skin echo
  Eigen::Vector3d p = e;
  const Eigen::Vector3d step = dr_ * d;
  int i = 0;
  for (; i < i_exit; ++i, p += step) {
    const int tk = tis[i];
    float coherent = pending, loss = 1.0f;
    pending = 0.0f;
    const float gain = T * tgc_[static_cast<std::size_t>(i)];
    if (tk != prev) {
      if (bone_[tk]) {
        if (!bone_[prev]) {  // soft tissue -> bone: strong echo, little gets through
          coherent += bone_refl;
          pending = 0.5f * bone_refl;
          loss = bone_trans;
        }
      } else if (!bone_[prev]) {
        // Border echo from the echogenicity contrast, centred on the interface (between
        // samples i - 1 and i): half on each side, so that a lesion's near and far walls both
        // lie on its true surface (docs/bmode.md).
        const float sp = 0.75f * spec_gain * std::abs(echo_[tk] - echo_[prev]);
        if (i > 0) {
          re[i - 1] += gain_before * sp;
          coherent += sp;
        } else {
          coherent += 2.0f * sp;
        }
      }
      prev = tk;
    }
    if (targets) coherent += extra_[static_cast<std::size_t>(i)];
    float sr = 0.0f, si = 0.0f;
    if (echo_[tk] > 0.0f) {
      speckle(p, tk, sr, si);
      sr *= echo_[tk];
      si *= echo_[tk];
    }
    re[i] = gain * (sr + coherent);
    im[i] = gain * si;
    gain_before = gain;
    T *= step_[tk] * loss;
  }
  for (; i < ns; ++i) re[i] = im[i] = 0.0f;  // beyond the body: air returns nothing
  return true;
}

void BModeSimulator::detect_beam(int j, std::uint64_t frame_index) {
  const int nb = g_.beams, ns = g_.samples_per_beam;
  if (!contact_[static_cast<std::size_t>(j)]) return;
  // Lateral PSF across the neighbouring beams (depth-dependent weights).
  float* tr = tre_.data();
  float* ti = tim_.data();
  std::fill(tr, tr + ns, 0.0f);
  std::fill(ti, ti + ns, 0.0f);
  for (int k = -kLateralTaps; k <= kLateralTaps; ++k) {
    const int jj = j + k;
    if (jj < 0 || jj >= nb || !contact_[static_cast<std::size_t>(jj)]) continue;
    const float* w = lateral_w_.data() + static_cast<std::size_t>(k + kLateralTaps) * ns;
    const float* a = re_.data() + static_cast<std::size_t>(jj) * ns;
    const float* b = im_.data() + static_cast<std::size_t>(jj) * ns;
    for (int i = 0; i < ns; ++i) {
      tr[i] += w[i] * a[i];
      ti[i] += w[i] * b[i];
    }
  }
  // Axial PSF, electronic noise, envelope detection (intensity).
  const float noise = static_cast<float>(std::pow(10.0, p_.noise_db / 20.0)) * kInvRayleighMean;
  const std::uint32_t nbase = fold(frame_index * 0x9e3779b97f4a7c15ull ^ (seed_ + 0x1234567ull)) +
                              static_cast<std::uint32_t>(j * ns);
  float* inten = inten_.data() + static_cast<std::size_t>(j) * ns;
  for (int i = 0; i < ns; ++i) {
    float r = 0.0f, q = 0.0f;
    for (int m = -kAxialTaps; m <= kAxialTaps; ++m) {
      const int ii = std::clamp(i + m, 0, ns - 1);
      r += axial_w_[m + kAxialTaps] * tr[ii];
      q += axial_w_[m + kAxialTaps] * ti[ii];
    }
    const std::uint32_t h = avalanche(nbase + static_cast<std::uint32_t>(i));
    r += noise * gauss_[h & kGaussMask];
    q += noise * gauss_[(h >> kGaussBits) & kGaussMask];
    inten[i] = r * r + q * q;
  }
}

void BModeSimulator::compress_beam(int j) {
  const int nb = g_.beams, ns = g_.samples_per_beam;
  float* gray = gray_.data() + static_cast<std::size_t>(j) * ns;
  if (!contact_[static_cast<std::size_t>(j)]) {
    std::fill(gray, gray + ns, 0.0f);
    return;
  }
  // Incoherent smoothing (speckle reduction, like compounding): intensity over the
  // neighbouring beams in contact and samples, weights 1-2-1 in each direction.
  const float* c = inten_.data() + static_cast<std::size_t>(j) * ns;
  const float* l = (j > 0 && contact_[static_cast<std::size_t>(j - 1)]) ? c - ns : c;
  const float* r = (j + 1 < nb && contact_[static_cast<std::size_t>(j + 1)]) ? c + ns : c;
  const float a_log = static_cast<float>(4095.0 / p_.dynamic_range_db * 10.0 * std::log10(2.0));
  const float b_log = static_cast<float>(4095.0 / p_.dynamic_range_db * (p_.gain_db + p_.dynamic_range_db) + 0.5);
  for (int i = 0; i < ns; ++i) {
    const int i0 = i > 0 ? i - 1 : 0, i1 = i + 1 < ns ? i + 1 : ns - 1;
    const float lat_l = l[i0] + 2.0f * l[i] + l[i1];
    const float lat_c = c[i0] + 2.0f * c[i] + c[i1];
    const float lat_r = r[i0] + 2.0f * r[i] + r[i1];
    const float in = (lat_l + 2.0f * lat_c + lat_r) * (1.0f / 16.0f);
    const float v = a_log * std::log2(std::max(in, 1e-24f)) + b_log;  // 0..4095 over the range
    gray[i] = gray_map_[static_cast<std::size_t>(std::min(4095.0f, std::max(0.0f, v)))];
  }
}

void BModeSimulator::render(const Eigen::Isometry3d& pose, std::uint64_t frame_index, cv::Mat& out) {
  const int nb = g_.beams, ns = g_.samples_per_beam;
  if (out.rows != g_.height_px || out.cols != g_.width_px || out.type() != CV_8UC1 || !out.isContinuous())
    out.release();
  out.create(g_.height_px, g_.width_px, CV_8UC1);
  for (int j = 0; j < nb; ++j) contact_[static_cast<std::size_t>(j)] = form_beam(j, pose) ? 1 : 0;
  for (int j = 0; j < nb; ++j) detect_beam(j, frame_index);
  for (int j = 0; j < nb; ++j) compress_beam(j);

  // Scan conversion (bilinear in beam angle and depth, on the log-compressed samples).
  std::uint8_t* o = out.ptr<std::uint8_t>();
  std::memset(o, 0, static_cast<std::size_t>(g_.width_px) * static_cast<std::size_t>(g_.height_px));
  const float* gd = gray_.data();
  for (const LutEntry& e : lut_) {
    const float* a = gd + e.index;
    const float* b = a + ns;
    const float top = a[0] + e.ws * (a[1] - a[0]);
    const float bot = b[0] + e.ws * (b[1] - b[0]);
    o[e.pixel] = static_cast<std::uint8_t>(top + e.wb * (bot - top) + 0.5f);
  }
}

}  // namespace robus::sim
