#pragma once
// A small session with every stream, shared by the suites that write and read sessions: poses at
// 120 Hz for 1 s (x = 10 mm per sample, turning about x; sample 7 INVALID), a 1 kHz wrench,
// `frames` 64x48 frames of seeded noise at 7 Hz (0.2 x 0.3 mm pixels), joints, commands, two
// annotations and a calibration document.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <random>

#include "io/session.h"

namespace robus::test {

inline io::Session small_session(std::size_t frames = 5) {
  io::Session s;
  std::mt19937 rng(11);
  io::PoseStream p;
  for (int i = 0; i < 120; ++i) {
    p.t.push_back(i / 120.0);
    p.position.emplace_back(0.01 * i, -0.02, 0.15);
    p.orientation.push_back(Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d::UnitX())));
    p.status.push_back(i == 7 ? 0 : 1);
  }
  s.probe_pose = p;
  io::WrenchStream w;
  for (int i = 0; i < 1000; ++i) {
    w.t.push_back(i * 1e-3);
    w.force.emplace_back(0.1, 0.2, -12.0 - 0.001 * i);
    w.torque.emplace_back(0.0, 0.01, 0.0);
  }
  s.wrench = w;
  io::UltrasoundStream u;
  u.width = 64;
  u.height = 48;
  u.spacing_x_m = 2e-4;
  u.spacing_y_m = 3e-4;
  u.image_to_probe(0, 3) = -0.0064;
  for (std::size_t i = 0; i < frames; ++i) {
    u.t.push_back(i / 7.0);
    for (int k = 0; k < u.width * u.height; ++k) u.pixels.push_back(static_cast<std::uint8_t>(rng() % 256));
  }
  s.ultrasound = u;
  io::JointStream j;
  j.t = {0.0, 0.001, 0.002};
  j.q = Eigen::MatrixXd::Random(3, 7);
  j.dq = Eigen::MatrixXd::Random(3, 7);
  j.tau = Eigen::MatrixXd::Random(3, 7);
  s.joint_state = j;
  io::CommandStream c;
  c.t = {0.0, 0.001};
  c.channels["tau_command"] = Eigen::MatrixXd::Random(2, 7);
  c.units["tau_command"] = "N m";
  s.commands = c;
  s.annotations.push_back({1.0, 2.5, "liver", "sagittal", "right lobe, looking for lesions"});
  s.annotations.push_back({3.0, 4.0, "gallbladder", "transverse", ""});
  s.metadata["calibration"] = {{"image_to_probe", "identity"}, {"sensor_to_probe", {1, 2, 3}}};
  return s;
}

}  // namespace robus::test
