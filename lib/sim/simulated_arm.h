#pragma once
// The simulated arm (`--arm sim`): a MuJoCo plant compiled from the same URDF as the controller's
// model (its own robot::SerialChain, never the controller's RobotModel) but deliberately
// different from it — joint damping and friction, a payload error, torque
// noise — stepped at 1 kHz, carrying the probe and pressing on the digital phantom through the
// tissue-contact model, with a wrist F/T sensor (noise, bias) and B-mode images from the probe
// pose. Like a real Franka it compensates gravity itself, with its own nominal model (which does
// not know the payload error).
#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "arm/arm_interface.h"
#include "arm/image_source.h"
#include "robot/joint_friction.h"
#include "robot/serial_chain.h"
#include "sim/bmode.h"
#include "sim/phantom.h"
#include "sim/sensors.h"
#include "sim/tissue_contact.h"

struct mjModel_;
struct mjData_;

namespace robus::sim {

struct SimulatedArmOptions {
  // The probe on the flange: flange -> probe face centre (the scan configuration's tool), and
  // the flange link (empty: the URDF's single leaf link).
  Eigen::Isometry3d tool = Eigen::Isometry3d::Identity();
  std::string tip_link;
  double timestep_s = 0.001;
  // The start posture (the default suits the built-in Panda). It must lie inside the URDF's
  // position limits by initial_q_margin_rad (the safety layer's stop margin), or the arm is
  // refused before it moves.
  arm::Vector7d initial_q = (arm::Vector7d() << 0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785).finished();
  double initial_q_margin_rad = 0.0;
  double joint_damping = 0.4;        // N m s / rad, every joint (the controller's model has none)
  // N m per joint: Coulomb friction loss with true stiction (MuJoCo's friction constraint).
  robot::JointVector joint_friction = robot::JointVector::Constant(0.15);
  // Velocity-dependent friction on top (the identified sigmoid, or Coulomb + viscous + Stribeck):
  // its viscous part joins the damping (integrated implicitly), its Coulomb level joins the
  // friction loss, the rest (the sigmoid, the Stribeck excess) is applied as a torque each cycle,
  // bounded by what would stop the joint in one step (explicit friction never reverses a joint).
  robot::JointFrictionParameters friction;
  // Mass on the last link the controller does not know (kg; a wrongly configured tool). Positive:
  // the plant carries it, as a solid cylinder of payload_radius_m x payload_length_m along the
  // last link's z with its centre at payload_offset_m (mass and inertia). Negative: the plant is
  // lighter than the arm's own gravity model believes (that model carries -payload_error_kg).
  double payload_error_kg = 0.25;
  Eigen::Vector3d payload_offset_m{0.0, 0.0, 0.05};  // its centre of mass in the last link's frame
  double payload_radius_m = 0.03, payload_length_m = 0.12;
  double torque_noise_Nm = 0.02;     // per joint, per cycle
  // The torque command reaches the motors this many cycles late (a Redis round trip: 1-2).
  int command_latency_cycles = 0;
  // The F/T bias drifts by this much per second (N/s), along a direction fixed by the seed.
  double ft_bias_drift_N_per_s = 0.0;
  // Like a real Franka or KUKA the arm compensates gravity itself (with its nominal model); false:
  // a driver that does not, whose controller must add g(q) to its torques.
  bool compensate_gravity = true;
  std::uint64_t seed = 1;
  // Pose of the phantom frame in the robot base frame (phantom RAS -> base). Default: phantom
  // y (anterior) up along base z, head along base +x, origin 0.50 m in front of the base,
  // 0.20 m below it (a bed lower than the robot base: every pose of the transverse and sagittal
  // serpentines is then reachable with the joints 0.1 rad inside their limits).
  Eigen::Isometry3d base_from_phantom = default_phantom_placement();
  bool images = true;
  double image_rate_hz = 7.0;
  ProbeGeometry probe;
  // Fault injection for tests of the controller's safety stops (negative: never). From this
  // time on the F/T reads non-finite values, or stops updating (a frozen, stale sensor).
  double fault_ft_nonfinite_at_s = -1.0;
  double fault_ft_freeze_at_s = -1.0;
  TissueContactOptions contact;
  ForceTorqueSensorOptions ft;
  static Eigen::Isometry3d default_phantom_placement();
};

struct SimulatedImage {
  double t = -1.0;
  std::uint64_t index = 0;
  cv::Mat pixels;
  Eigen::Isometry3d probe_in_phantom = Eigen::Isometry3d::Identity();
};

// It is also the image source of its probe (B-mode frames at the probe pose).
class SimulatedArm : public arm::Arm, public arm::ImageSource {
 public:
  // `urdf_text`: the arm's URDF (robot::read_urdf). Throws std::invalid_argument for a URDF that
  // is not a serial 7-DOF arm or a start posture outside its joint limits, RuntimeFailure when
  // MuJoCo cannot build the plant.
  SimulatedArm(const std::string& urdf_text, const Phantom& phantom, const SimulatedArmOptions& options = {});
  ~SimulatedArm() override;
  SimulatedArm(const SimulatedArm&) = delete;
  SimulatedArm& operator=(const SimulatedArm&) = delete;

  arm::ArmInfo info() const override { return {"sim", chain_.robot_name, "robus simulated bench", 7, true}; }
  double cycle_s() const override { return o_.timestep_s; }
  arm::JointState joint_state() const override { return state_; }
  arm::ForceTorque wrench() const override { return wrench_; }
  // Throws SafetyStop on a non-finite command (the arm keeps its last safe command: zero).
  void command(const arm::Vector7d& tau) override;
  bool gravity_compensated() const override { return o_.compensate_gravity; }
  void wait_cycle() override;
  arm::UltrasoundStreamInfo stream_info() const override {
    return {o_.images, o_.image_rate_hz, o_.probe.width_px, o_.probe.height_px};
  }
  bool latest(arm::UltrasoundFrame& frame) const override;

  // Ground truth for tests and figures.
  double time() const { return state_.t; }
  const ContactState& contact() const { return contact_.state(); }
  Eigen::Isometry3d probe_in_base() const;     // probe face frame in the base frame
  Eigen::Isometry3d probe_in_phantom() const;  // ... in the phantom frame
  const std::optional<SimulatedImage>& latest_image() const { return image_; }
  const SimulatedArmOptions& options() const { return o_; }
  const BModeSimulator* bmode() const { return bmode_.get(); }
  // g(q) of the arm's own nominal model at the current state (what it adds when it compensates).
  arm::Vector7d nominal_gravity() const { return Eigen::Map<const arm::Vector7d>(gravity_); }

 private:
  void sense();
  void add_payload(mjModel_* model, double mass_kg) const;
  // The velocity-dependent friction torque the plant applies this cycle (resisting the motion).
  arm::Vector7d velocity_friction() const;

  robot::SerialChain chain_;  // the plant's own copy of the description
  const Phantom& phantom_;
  SimulatedArmOptions o_;
  mjModel_* m_ = nullptr;     // the plant (with damping, friction, payload)
  mjData_* d_ = nullptr;
  mjModel_* nominal_ = nullptr;  // for the arm's own gravity compensation
  mjData_* nominal_d_ = nullptr;
  int body_ = -1;             // MuJoCo body of the last moving link
  TissueContact contact_;
  ForceTorqueSensor ft_;
  std::unique_ptr<BModeSimulator> bmode_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  arm::Vector7d command_ = arm::Vector7d::Zero();
  // The commands in flight (command_latency_cycles + 1 slots, the oldest applied next).
  std::vector<arm::Vector7d> in_flight_;
  std::size_t in_flight_next_ = 0;
  Eigen::Vector3d ft_drift_direction_ = Eigen::Vector3d::UnitX();
  arm::JointState state_;
  arm::ForceTorque wrench_;
  std::optional<SimulatedImage> image_;
  double next_image_t_ = 0.0;
  std::uint64_t frames_ = 0;
  double gravity_[64] = {};  // nominal gravity torques (nv <= 64)
  Eigen::Isometry3d phantom_from_base_;
};

}  // namespace robus::sim
