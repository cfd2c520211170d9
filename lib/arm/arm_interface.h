#pragma once
// The one interface through which robus drives an arm: joint state and F/T in, joint torques
// out, on a cycle clock. The scan runner and the stiffness probe (lib/scan) drive an arm only
// through this; the simulated arm (lib/sim/simulated_arm) implements it, and so will the
// real-driver transports. lib/control knows no arm: it computes torques from states.
//
// Lifecycle: an arm is connected when it is constructed (a transport checks the robot's identity
// and joint count there and throws if they do not match); start() is called before the first
// command, stop() after the last one, on every path (arm::ArmSession does both). health() says
// whether the arm can still be driven and why not.
//
// Failures: an implementation throws SafetyStop (core/errors.h) when it refuses to go on (a
// non-finite command, a tripped limit, its driver holding the arm) and may throw any other
// std::exception when its transport fails (a lost connection, a protocol error, deadlines
// missed beyond its budget). The scan runner turns every one of them into a safety stop (exit
// 3): it brakes the arm where it still can and writes the session up to the failure
// (tests/test_scan_runner.cpp, ATransportFailureIsASafetyStopAndTheRecordingSurvives).
//
// The ultrasound images are not the arm's: they come from an image source of their own
// (arm/image_source.h), the simulated probe or a scanner behind PLUS.
#include <Eigen/Core>
#include <string>

namespace robus::arm {

using Vector7d = Eigen::Matrix<double, 7, 1>;

struct JointState {
  double t = 0.0;                         // s, the arm's clock
  Vector7d q = Vector7d::Zero();          // rad
  Vector7d dq = Vector7d::Zero();         // rad/s
  Vector7d tau = Vector7d::Zero();        // measured joint torque, N m
};

// Wrist F/T reading: the wrench the tool applies on the environment, in the sensor frame,
// about the sensor origin (the convention of the SAI F/T driver's negated readings).
struct ForceTorque {
  double t = 0.0;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // N
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();  // N m
  bool valid = false;
};

// What an arm says about itself (for logs, provenance and the identity check).
struct ArmInfo {
  std::string transport;  // "sim", "redis://127.0.0.1:6379/sai"
  std::string robot;      // the robot's name (URDF robot name, or the driver's robot name)
  std::string driver;     // who drives it ("robus simulated bench", "arm-sim 1.2", "SAI driver")
  int joints = 7;
  bool deterministic = true;  // same inputs, same run (false for real time)
};

struct ArmHealth {
  bool ok = true;
  std::string detail;  // why not, when !ok
};

class Arm {
 public:
  virtual ~Arm() = default;
  virtual ArmInfo info() const = 0;
  virtual ArmHealth health() const { return {}; }
  // Take control (a transport announces the controller, e.g. OpenSai's is_running).
  virtual void start() {}
  // Release: zero torque, the controller announced gone. Never throws; idempotent.
  virtual void stop() noexcept {}
  virtual double cycle_s() const = 0;            // control period (1 ms)
  virtual JointState joint_state() const = 0;
  virtual ForceTorque wrench() const = 0;
  // Torque command for the next cycle, excluding gravity when gravity_compensated() (as a real
  // Franka expects). Non-finite commands are refused by implementations (safety).
  virtual void command(const Vector7d& tau) = 0;
  virtual bool gravity_compensated() const = 0;
  // Advance one cycle: a simulation steps its physics; a real transport waits for the next
  // state from its driver.
  virtual void wait_cycle() = 0;
};

// start() now, stop() when the scope ends, however it ends.
class ArmSession {
 public:
  explicit ArmSession(Arm& arm) : arm_(arm) { arm_.start(); }
  ~ArmSession() { arm_.stop(); }
  ArmSession(const ArmSession&) = delete;
  ArmSession& operator=(const ArmSession&) = delete;

 private:
  Arm& arm_;
};

}  // namespace robus::arm
