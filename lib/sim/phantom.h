#pragma once
// The digital abdominal phantom: geometry, materials and the stiffness field.
//
// Frame (the paper's RAS anatomical frame of the phantom), metres:
//   origin  centre of the phantom's footprint on the table top
//   +x      toward the phantom's (patient's) Right      x in [-W_left, +W_right] ~ +-0.15
//   +y      Anterior: up, away from the table          skin apex ~0.17 above the table
//   +z      Superior: toward the head                  z in [-0.175, +0.175]
// "Left" in robus always means the patient's left (-x), as in RAS.
//
// The skin is y = S(x, z) = (H(z) + B(x, z)) * (1 - |x / W(z, side)|^p)^(1/q) over the footprint
// |x| < W(z, side), |z| <= L, with flanks that become vertical at the table, a chest that is
// wider and higher than the pelvis, a different half-width left and right, and Gaussian
// bumps B (umbilicus, epigastric hollow, a ridge along the costal margin, a lower-right bulge).
// The ends z = +-L are vertical cut faces, as on a commercial phantom block.
//
// The costal margin (the rib boundary) is z = b(x) = z_xiphoid - a_side |x|^gamma: left and
// right arches meeting at the xiphoid. The rib region is z > b(x): rib bones run parallel to
// the margin under a soft layer, with the sternum on the midline; the contact stiffness there
// is high (intercostal spaces are filled with stiff elastomer, as in phantom rib blocks).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace robus::sim {

enum class Tissue : std::uint8_t {
  kOutside = 0,  // air or gel above the skin / outside the phantom
  kFat,          // subcutaneous layer
  kSoftTissue,   // muscle and generic background
  kLiver,
  kGallbladder,
  kPancreas,
  kKidney,
  kAorta,
  kIvc,
  kRib,
  kSternum,
  kSpine,
  kLesionEchogenic,
  kCyst,
  kLesionHypoechoic,
  kCount
};

const char* tissue_name(Tissue t);

struct TissueProperties {
  float echogenicity;        // mean backscatter amplitude, 0..1
  float attenuation;         // dB / (cm MHz)
  float speckle_scale_m;     // correlation length of the speckle
  bool bone;                 // reflects strongly and shadows everything beneath
};

// Axis-aligned ellipsoid rotated about +y by `yaw` (rad).
struct Ellipsoid {
  std::string name;
  Tissue tissue;
  Eigen::Vector3d center;
  Eigen::Vector3d semi_axes;
  double yaw = 0.0;
  bool contains(const Eigen::Vector3d& p) const;
  double volume() const;
};

// A vessel: a cylinder parallel to z between z0 and z1.
struct Vessel {
  std::string name;
  Tissue tissue;
  double x, y, radius, z0, z1;
  bool contains(const Eigen::Vector3d& p) const;
};

struct Lesion {
  std::string name;
  std::string kind;   // "echogenic", "cyst", "hypoechoic"
  std::string organ;  // host organ
  Tissue tissue;
  Eigen::Vector3d center;
  double diameter;    // m (spheres)
  double volume() const;
};

struct PhantomOptions {
  double half_length = 0.175;        // L, m (head-to-toe 0.35 m)
  double half_width_right = 0.150;   // W at z = 0 on the right (+x)
  double half_width_left = 0.144;    // on the left (-x): slightly asymmetric
  double height = 0.165;             // H at z = 0 (apex above the table)
  double exponent_lateral = 2.4;     // p: > 2 flattens the top
  double exponent_vertical = 2.0;    // q
  double xiphoid_z = 0.065;          // z of the costal margin on the midline
  double margin_a_right = 1.45;      // b(x) = xiphoid_z - a |x|^gamma
  double margin_a_left = 1.30;
  double margin_gamma = 1.3;
  double skin_to_bone = 0.014;       // soft layer over the ribs, m
  double rib_radius = 0.006;
  double rib_pitch = 0.024;
  double fat_thickness = 0.008;
  double k_soft = 900.0;             // soft-tissue contact stiffness, N/m
  double k_rib = 6000.0;             // over the rib cage, N/m
  double rib_transition = 0.003;     // m, width of the stiffness transition at the margin
  // A softer, more deformable region (lower left quadrant) where sliding is hardest.
  Eigen::Vector2d deformable_center{-0.05, -0.08};  // (x, z)
  double deformable_radius = 0.04;
  double deformable_softening = 0.35;  // fraction of k_soft removed at its centre
  // The lesions (spheres): unset, the default five (Phantom::default_lesions()); a lesion list
  // (sim/lesion_list.h, phantom-sim --lesions) replaces them, an empty one leaves none.
  std::optional<std::vector<Lesion>> lesions;
};

struct RayHit {
  double t;                  // distance along the (unit) ray
  Eigen::Vector3d point;
  Eigen::Vector3d normal;    // outward unit normal of the skin at the hit
};

// A triangle mesh with per-vertex normals (SI units).
struct SkinMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3d> normals;
  std::vector<Eigen::Vector3i> triangles;
  double area() const;
};

class Phantom {
 public:
  explicit Phantom(const PhantomOptions& options = {});
  const PhantomOptions& options() const { return o_; }

  // --- skin -----------------------------------------------------------------------------
  double half_width(double z, bool right) const;   // W(z) on one side
  double crown_height(double z) const;             // H(z)
  bool in_footprint(double x, double z) const;
  // Skin height S(x, z); -1 outside the footprint.
  double skin_height(double x, double z) const;
  // Outward unit normal of the top surface at (x, z) (inside the footprint).
  Eigen::Vector3d skin_normal(double x, double z) const;
  // Skin point above (x, z).
  Eigen::Vector3d skin_point(double x, double z) const { return {x, skin_height(x, z), z}; }
  bool inside_body(const Eigen::Vector3d& p) const;
  // First-order distance below the skin (positive inside): (S - y) / |(-dS/dx, 1, -dS/dz)|.
  double depth_below_skin(const Eigen::Vector3d& p) const;
  // Intersection of a ray with the phantom surface (top and end faces), if any within tmax.
  std::optional<RayHit> raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_dir,
                                double tmax) const;
  // The true skin as a mesh: the top surface parameterised by the cross-section angle and z,
  // `n_theta` x `n_z` quads (no end faces, no bottom).
  SkinMesh skin_mesh(int n_theta = 240, int n_z = 280) const;

  // --- materials ------------------------------------------------------------------------
  Tissue tissue_at(const Eigen::Vector3d& p) const;
  // The same with the depth below the skin already known (a beam marcher knows it), which
  // saves the skin-normal evaluation; `depth` must equal depth_below_skin(p) to within the
  // accuracy the caller accepts. Points with depth <= 0 are outside.
  Tissue tissue_at_depth(const Eigen::Vector3d& p, double depth) const;
  // Depth below which only organs, vessels, lesions and the spine remain (no skin layers).
  double layered_depth() const { return o_.skin_to_bone + 2.0 * o_.rib_radius; }
  static const TissueProperties& properties(Tissue t);
  bool is_bone(const Eigen::Vector3d& p) const;

  // --- ribs and stiffness ---------------------------------------------------------------
  // z of the costal margin at lateral position x.
  double rib_margin_z(double x) const;
  bool over_ribs(double x, double z) const { return z > rib_margin_z(x); }
  // The rib boundary on the skin for one side (right = +x), from the midline to the flank,
  // sampled every `step` metres of x.
  std::vector<Eigen::Vector3d> rib_boundary(bool right, double step = 0.002) const;
  // Contact stiffness of the skin at (x, z) for the probe (N/m): soft tissue with a mild
  // lateral increase and the deformable region, rising to k_rib across the costal margin.
  double contact_stiffness(double x, double z) const;
  // Soft-tissue part only (without the rib cage), for the deformable-region figure.
  double soft_stiffness(double x, double z) const;

  const std::vector<Ellipsoid>& organs() const { return organs_; }
  const std::vector<Vessel>& vessels() const { return vessels_; }
  const std::vector<Lesion>& lesions() const { return lesions_; }
  // The phantom's five lesions: a 20 mm echogenic hepatic metastasis, a 12 mm hepatic and a
  // 14 mm renal cyst, a 15 mm hypoechoic hepatic and a 12 mm hypoechoic pancreatic lesion.
  static std::vector<Lesion> default_lesions();

  // Bounding box of the body (m).
  Eigen::Vector3d box_min() const;
  Eigen::Vector3d box_max() const;

 private:
  double bumps(double x, double z) const;
  bool in_rib_bone(const Eigen::Vector3d& p, double depth) const;

  PhantomOptions o_;
  std::vector<Ellipsoid> organs_;
  std::vector<Vessel> vessels_;
  std::vector<Lesion> lesions_;
};

}  // namespace robus::sim
