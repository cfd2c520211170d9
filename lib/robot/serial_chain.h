#pragma once
// A serial 7-DOF arm as its URDF describes it: the chain from the root link to the flange, the
// limits of its joints, the fixed offset of the flange, and the MuJoCo model compiled from the
// geometry-stripped text. Both the controller's model (lib/control/robot_model.h) and the
// simulated plant (lib/sim/simulated_arm.h) are built from a SerialChain, each its own copy:
// the plant may then differ from the model (damping, friction, payload) without either knowing
// the other.
//
// Frames: "base" = the URDF root link frame (MuJoCo's world).
#include <Eigen/Geometry>
#include <array>
#include <limits>
#include <memory>
#include <string>

struct mjModel_;

namespace robus::robot {

inline constexpr int kDof = 7;

// Limits of one actuated joint as written in the URDF. A continuous joint has lower = -inf and
// upper = +inf. velocity (rad/s) and effort (N m) are 0 when the URDF gives no <limit>.
struct JointLimits {
  std::string name;
  bool continuous = false;
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  double velocity = 0.0;
  double effort = 0.0;
};

struct SerialChainOptions {
  // Link whose frame is the flange. Empty: the single leaf link of the URDF tree (an error if
  // the tree has several leaves).
  std::string tip_link;
};

struct MjModelDeleter {
  void operator()(mjModel_* m) const;
};

struct SerialChain {
  std::string robot_name, base_link, tip_link;
  std::string last_moving_link;                   // child link of the 7th joint (the MuJoCo body of the flange)
  std::array<JointLimits, kDof> limits;           // chain order, root to tip
  std::array<int, kDof> mujoco_joint{};           // MuJoCo joint id per chain joint (hinge k has dof k)
  int mujoco_body = -1;                           // MuJoCo body of last_moving_link
  Eigen::Isometry3d flange_offset = Eigen::Isometry3d::Identity();  // last moving link -> flange
  std::unique_ptr<mjModel_, MjModelDeleter> mujoco;  // compiled from the stripped URDF, MuJoCo's default options
};

// Parse, validate and compile a serial arm with exactly 7 revolute/continuous joints between
// the root link and the tip link. Throws std::invalid_argument ("robot model: ...") on a
// malformed URDF, a chain without exactly 7 revolute/continuous joints (or with other movable
// joints anywhere), a moving link without an <inertial>, a revolute joint without <limit>, or
// non-finite values.
SerialChain load_serial_chain(const std::string& urdf_text, const SerialChainOptions& options = {});

// The URDF text with <visual> and <collision> elements (and comments) removed: what is given to
// mj_loadXML through a virtual file system (meshes are never needed, nor available).
std::string strip_geometry(const std::string& urdf_text);

// A robot description and where it came from (for messages).
struct UrdfText {
  std::string text;
  std::string source;  // the file, or "<built-in panda_arm.urdf>"
};

// The compiled-in default robot (examples/robots/panda_arm.urdf, a Franka Panda).
const char* default_robot_urdf();
// `path` empty: the default robot. Throws std::invalid_argument("PATH: cannot open: REASON") when
// the file cannot be read.
UrdfText read_urdf(const std::string& path);

}  // namespace robus::robot
