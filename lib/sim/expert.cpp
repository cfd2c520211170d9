#include "sim/expert.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <nlohmann/json.hpp>

namespace robus::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

double min_jerk(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
}

ExamMove area_move(const std::string& area, const std::string& organ, const std::string& plane,
                   const std::string& note, double x0, double z0, double x1, double z1, double duration,
                   double f0, double f1, double tilt_t = 0.0, double tilt_b = 0.0) {
  ExamMove m;
  m.area = area;
  m.organ = organ;
  m.plane = plane;
  m.note = note;
  m.x0 = x0;
  m.z0 = z0;
  m.x1 = x1;
  m.z1 = z1;
  m.duration_s = duration;
  m.force_start_N = f0;
  m.force_end_N = f1;
  m.tilt_t_rad = tilt_t;
  m.tilt_b_rad = tilt_b;
  return m;
}

ExamMove dwell(const ExamMove& like, double x, double z, double duration, double force) {
  ExamMove m = like;
  m.x0 = m.x1 = x;
  m.z0 = m.z1 = z;
  m.duration_s = duration;
  m.force_start_N = m.force_end_N = force;
  m.dwell = true;
  m.note = like.note + " (held still)";
  return m;
}

// Transitions get their geometry from their neighbours when the plan is finalised.
ExamMove transition(double duration, bool lift, double force = 4.0) {
  ExamMove m;
  m.duration_s = duration;
  m.lift = lift;
  m.force_start_N = m.force_end_N = lift ? 0.0 : force;
  return m;
}

}  // namespace

Eigen::Isometry3d probe_pose_on_skin(const Phantom& phantom, double x, double z, const std::string& plane,
                                     double tilt_t, double tilt_b, double indentation) {
  const Eigen::Vector3d n0 = phantom.skin_normal(x, z);
  const Eigen::Vector3d axis = plane == "transverse" ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ();
  Eigen::Vector3d t = (axis - axis.dot(n0) * n0).normalized();
  Eigen::Vector3d b = n0.cross(t);
  const Eigen::Matrix3d tilt = (Eigen::AngleAxisd(tilt_t, t) * Eigen::AngleAxisd(tilt_b, b)).toRotationMatrix();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = tilt * t;
  T.linear().col(1) = tilt * b;
  T.linear().col(2) = tilt * n0;
  T.translation() = phantom.skin_point(x, z) - indentation * n0;
  return T;
}

std::vector<ExamMove> default_exam_plan(const Phantom& ph) {
  std::vector<ExamMove> plan;
  const double deg = kPi / 180.0;
  // Liver, sagittal, subcostal: just below the right costal margin, the beam tilted 25 deg
  // toward the head to look under the ribs; three passes and a dwell over the lesion.
  const double lx0 = 0.03, lx1 = 0.11;
  const double lz0 = ph.rib_margin_z(lx0) - 0.020, lz1 = ph.rib_margin_z(lx1) - 0.018;
  auto liver = area_move("liver_sagittal", "liver", "sagittal", "right lobe, subcostal, looking for lesions",
                         lx0, lz0, lx1, lz1, 17.0, 10.0, 12.0, 0.0, -25.0 * deg);
  plan.push_back(transition(4.0, true));
  plan.push_back(liver);
  auto back = liver;
  std::swap(back.x0, back.x1);
  std::swap(back.z0, back.z1);
  back.force_start_N = 12.0;
  back.force_end_N = 11.0;
  plan.push_back(back);
  plan.push_back(dwell(liver, 0.068, ph.rib_margin_z(0.068) - 0.012, 8.0, 17.0));
  plan.push_back(liver);

  // Gallbladder, transverse, sliding head-to-toe over it.
  auto gb = area_move("gallbladder_transverse", "gallbladder", "transverse", "gallbladder, fundus to neck",
                      0.040, -0.045, 0.040, 0.025, 14.0, 9.0, 11.0);
  plan.push_back(transition(6.0, false));
  plan.push_back(gb);
  auto gb_back = gb;
  std::swap(gb_back.z0, gb_back.z1);
  plan.push_back(gb_back);
  plan.push_back(dwell(gb, 0.040, -0.008, 8.0, 15.0));
  plan.push_back(gb);

  // Pancreas, transverse, deeper: pressing harder.
  auto pa = area_move("pancreas_transverse", "pancreas", "transverse", "pancreas head to tail",
                      -0.010, -0.025, -0.010, 0.040, 14.0, 12.0, 15.0);
  plan.push_back(transition(5.0, false));
  plan.push_back(pa);
  auto pa_back = pa;
  std::swap(pa_back.z0, pa_back.z1);
  plan.push_back(pa_back);
  plan.push_back(dwell(pa, -0.02, 0.008, 8.0, 18.0));
  plan.push_back(pa);

  // Aorta, transverse, top to bottom and back.
  auto ao = area_move("aorta_transverse", "aorta", "transverse", "abdominal aorta",
                      -0.016, 0.030, -0.016, -0.120, 22.0, 8.0, 10.0);
  plan.push_back(transition(3.0, false));
  plan.push_back(ao);
  auto ao_back = ao;
  std::swap(ao_back.z0, ao_back.z1);
  plan.push_back(ao_back);

  // Kidneys, sagittal on the flanks, the beam tilted toward the midline.
  auto rk = area_move("right_kidney_sagittal", "right_kidney", "sagittal", "right kidney, flank",
                      0.112, -0.070, 0.112, 0.035, 20.0, 9.0, 12.0, 0.0, 0.0);
  plan.push_back(transition(6.0, true));
  plan.push_back(rk);
  auto rk_back = rk;
  std::swap(rk_back.z0, rk_back.z1);
  plan.push_back(rk_back);
  plan.push_back(dwell(rk, 0.112, -0.012, 8.0, 15.0));
  auto lk = area_move("left_kidney_sagittal", "left_kidney", "sagittal", "left kidney, flank, renal cyst",
                      -0.108, -0.060, -0.108, 0.045, 20.0, 9.0, 12.0, 0.0, 0.0);
  plan.push_back(transition(8.0, true));
  plan.push_back(lk);
  auto lk_back = lk;
  std::swap(lk_back.z0, lk_back.z1);
  plan.push_back(lk_back);
  plan.push_back(dwell(lk, -0.108, 0.018, 8.0, 15.0));

  // A redundant re-check of the gallbladder (what trim-scan should remove).
  auto recheck = gb;
  recheck.note = "gallbladder again, re-check";
  plan.push_back(transition(8.0, false));
  plan.push_back(recheck);
  plan.push_back(transition(3.0, true));

  // Give transitions their end points from their neighbours.
  for (std::size_t i = 0; i < plan.size(); ++i) {
    if (!plan[i].area.empty()) continue;
    const ExamMove* prev = i > 0 ? &plan[i - 1] : nullptr;
    const ExamMove* next = i + 1 < plan.size() ? &plan[i + 1] : nullptr;
    ExamMove& m = plan[i];
    const ExamMove& a = prev ? *prev : *next;
    const ExamMove& b = next ? *next : *prev;
    m.x0 = prev ? a.x1 : b.x0;
    m.z0 = prev ? a.z1 : b.z0;
    m.x1 = next ? b.x0 : a.x1;
    m.z1 = next ? b.z0 : a.z1;
    m.plane = a.plane;
    m.tilt_t_rad = a.tilt_t_rad;
    m.tilt_b_rad = a.tilt_b_rad;
  }
  return plan;
}

ExamResult simulate_freehand_exam(const Phantom& ph, const ExpertOptions& o, const FrameRenderer* renderer,
                                  const std::function<void(double)>& on_progress) {
  ExamResult r;
  r.plan = default_exam_plan(ph);
  for (auto& m : r.plan) m.duration_s *= o.time_scale;
  double total = 0.0;
  for (const auto& m : r.plan) {
    r.move_start_s.push_back(total);
    total += m.duration_s;
  }
  r.duration_s = total;

  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * kPi);
  const double ph1 = phase(rng), ph2 = phase(rng), ph3 = phase(rng), ph4 = phase(rng), ph5 = phase(rng);

  TissueContact contact(ph, o.contact);
  ForceTorqueSensor ft(o.ft);
  MotionCapture tracker(o.tracker);
  const double dt = 1.0 / o.control_rate_hz;
  const std::size_t steps = static_cast<std::size_t>(std::floor(total / dt)) + 1;

  io::Session& s = r.session;
  s.wrench = io::WrenchStream{};
  s.wrench->frame = "phantom";
  s.probe_pose = io::PoseStream{};
  s.probe_pose->frame = "phantom";
  if (renderer) {
    s.ultrasound = io::UltrasoundStream{};
    s.ultrasound->width = renderer->width;
    s.ultrasound->height = renderer->height;
    s.ultrasound->spacing_x_m = renderer->spacing_x_m;
    s.ultrasound->spacing_y_m = renderer->spacing_y_m;
    s.ultrasound->image_to_probe = renderer->image_to_probe;
  }
  s.wrench->t.reserve(steps);
  s.wrench->force.reserve(steps);
  s.wrench->torque.reserve(steps);

  // The bias is measured and removed before the exam (the sensor is zeroed off contact).
  const Wrench bias = ft.measure(Wrench{});
  double indentation = 0.0;  // the hand's force loop adjusts it
  std::size_t move = 0;
  double next_pose_t = 0.0, next_image_t = 0.0;
  std::uint64_t frame = 0;
  Eigen::Vector3d prev_centre = Eigen::Vector3d::Zero();
  bool prev_contact = false;
  for (std::size_t k = 0; k < steps; ++k) {
    const double t = k * dt;
    while (move + 1 < r.plan.size() && t >= r.move_start_s[move + 1]) ++move;
    const ExamMove& m = r.plan[move];
    const double tau = m.duration_s > 0 ? (t - r.move_start_s[move]) / m.duration_s : 1.0;
    const double sp = min_jerk(tau);
    double x = m.x0 + (m.x1 - m.x0) * sp, z = m.z0 + (m.z1 - m.z0) * sp;
    // Orientation: transitions turn the probe from the previous area's plane to the next.
    std::string plane = m.plane;
    double tilt_t = m.tilt_t_rad, tilt_b = m.tilt_b_rad;
    double blend_axis = -1.0;
    if (m.area.empty() && move + 1 < r.plan.size()) {
      const ExamMove& next = r.plan[move + 1];
      tilt_t += (next.tilt_t_rad - tilt_t) * sp;
      tilt_b += (next.tilt_b_rad - tilt_b) * sp;
      if (next.plane != m.plane) blend_axis = sp;
    }
    // Hand tremor (tangential, ~0.15 mm) and rocking during dwells.
    x += 0.00015 * std::sin(2 * kPi * 7.3 * t + ph1);
    z += 0.00015 * std::sin(2 * kPi * 5.1 * t + ph2);
    if (m.dwell) {
      x += 0.002 * std::sin(2 * kPi * 0.25 * t + ph3);
      tilt_t += 0.05 * std::sin(2 * kPi * 0.4 * t + ph4);
    }
    double force_des = m.force_start_N + (m.force_end_N - m.force_start_N) * tau;
    if (!m.lift) force_des += 0.8 * std::sin(2 * kPi * 0.3 * t + ph5) + 0.3 * std::sin(2 * kPi * 1.3 * t + ph1);
    Eigen::Isometry3d pose;
    if (m.lift) {
      indentation = -0.02 * std::sin(kPi * std::clamp(tau, 0.0, 1.0)) - 0.0005;
    }
    if (blend_axis >= 0.0) {
      // Blend the array axis between the two planes.
      const Eigen::Vector3d n0 = ph.skin_normal(x, z);
      const Eigen::Vector3d a = plane == "transverse" ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d b = plane == "transverse" ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
      Eigen::Vector3d axis = (1.0 - blend_axis) * a + blend_axis * b;
      Eigen::Vector3d tt = (axis - axis.dot(n0) * n0).normalized();
      Eigen::Vector3d bb = n0.cross(tt);
      const Eigen::Matrix3d tilt = (Eigen::AngleAxisd(tilt_t, tt) * Eigen::AngleAxisd(tilt_b, bb)).toRotationMatrix();
      pose = Eigen::Isometry3d::Identity();
      pose.linear().col(0) = tilt * tt;
      pose.linear().col(1) = tilt * bb;
      pose.linear().col(2) = tilt * n0;
      pose.translation() = ph.skin_point(x, z) - indentation * n0;
    } else {
      pose = probe_pose_on_skin(ph, x, z, plane, tilt_t, tilt_b, indentation);
    }
    const ContactState& cs = contact.step(pose, dt);
    // The expert's hand: a force loop on the indentation (time constant ~100 ms, a hand's
    // bandwidth; faster loops chatter against the tissue damping).
    if (!m.lift) {
      const double k_local = std::max(200.0, cs.stiffness_N_per_m);
      indentation += 0.01 * (force_des - cs.normal_force_N) / k_local;
      indentation = std::clamp(indentation, -0.005, 0.04);
    }
    // Recorded wrench: the force the probe applies on the tissue, through the F/T sensor.
    Wrench truth{-cs.force_on_probe, -cs.torque_on_probe};
    Wrench meas = ft.measure(truth);
    s.wrench->t.push_back(t);
    s.wrench->force.push_back(meas.force - bias.force);
    s.wrench->torque.push_back(meas.torque - bias.torque);
    if (cs.in_contact && prev_contact) r.path_length_m += (pose.translation() - prev_centre).norm();
    prev_centre = pose.translation();
    prev_contact = cs.in_contact;

    if (t + 1e-12 >= next_pose_t) {
      const TrackedPose tp = tracker.measure(pose);
      s.probe_pose->t.push_back(t);
      s.probe_pose->position.push_back(tp.valid ? tp.position : Eigen::Vector3d::Zero());
      s.probe_pose->orientation.push_back(tp.valid ? tp.orientation : Eigen::Quaterniond::Identity());
      s.probe_pose->status.push_back(tp.valid ? 1 : 0);
      next_pose_t += 1.0 / o.tracker.rate_hz;
    }
    if (renderer && t + 1e-12 >= next_image_t) {
      auto& u = *s.ultrasound;
      const std::size_t px = static_cast<std::size_t>(u.width) * static_cast<std::size_t>(u.height);
      u.pixels.resize(u.pixels.size() + px);
      renderer->render(pose, frame, u.pixels.data() + u.pixels.size() - px);
      u.t.push_back(t);
      ++frame;
      next_image_t += 1.0 / o.image_rate_hz;
    }
    if (on_progress && k % 10000 == 0) on_progress(static_cast<double>(k) / steps);
  }

  // Narration: one labelled range per contiguous visit of an area.
  for (std::size_t i = 0; i < r.plan.size();) {
    if (r.plan[i].area.empty()) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < r.plan.size() && r.plan[j + 1].area == r.plan[i].area) ++j;
    io::Annotation a;
    a.t_start = r.move_start_s[i];
    a.t_end = r.move_start_s[j] + r.plan[j].duration_s;
    a.organ = r.plan[i].organ;
    a.plane = r.plan[i].plane;
    a.text = r.plan[i].note;
    s.annotations.push_back(a);
    i = j + 1;
  }

  nlohmann::json plan = nlohmann::json::array();
  for (std::size_t i = 0; i < r.plan.size(); ++i) {
    const auto& m = r.plan[i];
    plan.push_back({{"t_start_s", r.move_start_s[i]}, {"duration_s", m.duration_s}, {"area", m.area},
                    {"organ", m.organ}, {"plane", m.plane}, {"from_xz_m", {m.x0, m.z0}}, {"to_xz_m", {m.x1, m.z1}},
                    {"force_N", {m.force_start_N, m.force_end_N}}, {"tilt_t_rad", m.tilt_t_rad},
                    {"tilt_b_rad", m.tilt_b_rad}, {"lift", m.lift}, {"dwell", m.dwell}});
  }
  s.metadata["exam_plan"] = plan;
  s.metadata["configuration"] = {{"generator", "phantom-sim freehand"},
                                 {"seed", o.seed},
                                 {"control_rate_hz", o.control_rate_hz},
                                 {"image_rate_hz", o.image_rate_hz},
                                 {"pose_rate_hz", o.tracker.rate_hz},
                                 {"pose_noise_m", o.tracker.position_noise_m},
                                 {"pose_noise_rad", o.tracker.orientation_noise_rad},
                                 {"time_scale", o.time_scale},
                                 {"true_path_length_m", r.path_length_m},
                                 {"duration_s", r.duration_s}};
  if (renderer) {
    std::vector<double> m(16);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) m[static_cast<std::size_t>(i * 4 + j)] = renderer->image_to_probe(i, j);
    s.metadata["calibration"] = {{"image_to_probe", m},
                                 {"pixel_spacing_m", {renderer->spacing_x_m, renderer->spacing_y_m}}};
  }
  if (on_progress) on_progress(1.0);
  return r;
}

}  // namespace robus::sim
