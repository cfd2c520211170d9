#include "bench/simulated_rig.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <opencv2/core.hpp>

#include "record/recorder.h"
#include "sim/bmode.h"
#include "sim/phantom.h"

namespace robus::bench {

using namespace record;
namespace {

constexpr double kPi = 3.14159265358979323846;

// Index of the last sample at or before t (0 when t precedes every sample).
std::size_t at_or_before(const std::vector<double>& ts, double t) {
  auto it = std::upper_bound(ts.begin(), ts.end(), t);
  return it == ts.begin() ? 0 : static_cast<std::size_t>(it - ts.begin() - 1);
}

}  // namespace

Calibration simulated_rig_calibration() {
  Calibration c;
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.linear() = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(-0.5, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  m.translation() = Eigen::Vector3d(0.015, -0.01, 0.12);  // up the handle: +z is away from the skin
  c.marker_to_probe = m;
  Eigen::Isometry3d s = Eigen::Isometry3d::Identity();
  s.linear() = Eigen::AngleAxisd(kPi / 6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  s.translation() = Eigen::Vector3d(0.0, 0.0, 0.09);
  c.sensor_to_probe = s;
  Eigen::Isometry3d tr = Eigen::Isometry3d::Identity();
  tr.linear() = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  tr.translation() = Eigen::Vector3d(0.6, 0.3, -0.2);
  c.tracker_to_phantom = tr;
  c.counts_per_force = 1000000.0;
  c.counts_per_torque = 1000000.0;
  return c;
}

struct SimulatedRig::Impl {
  sim::Phantom phantom;
  std::unique_ptr<sim::BModeSimulator> bmode;
  cv::Mat frame;
};

SimulatedRig::SimulatedRig(const SimulatedRigOptions& o) : impl_(new Impl) {
  sim::ExpertOptions eo;
  eo.seed = o.seed;
  eo.ft.seed = o.seed * 1000003ULL + 1;
  eo.tracker.seed = o.seed * 1000003ULL + 2;
  eo.time_scale = o.time_scale;
  exam_ = sim::simulate_freehand_exam(impl_->phantom, eo, nullptr);
  calibration_ = simulated_rig_calibration();
  if (o.images) {
    sim::ProbeGeometry g;
    g.width_px = o.image_width;
    g.height_px = o.image_height;
    impl_->bmode = std::make_unique<sim::BModeSimulator>(impl_->phantom, g, o.seed);
    calibration_.image_to_probe = impl_->bmode->image_to_probe();
    calibration_.spacing_x_m = impl_->bmode->spacing_x_m();
    calibration_.spacing_y_m = impl_->bmode->spacing_y_m();
  }

  const io::PoseStream& pose = *exam_.session.probe_pose;
  const io::WrenchStream& wrench = *exam_.session.wrench;
  const Calibration cal = calibration_;
  // The probe pose (phantom frame) at t: the last tracked sample; nullopt during a dropout.
  auto probe_at = [&pose](double t) -> std::optional<Eigen::Isometry3d> {
    const std::size_t i = at_or_before(pose.t, t);
    if (!pose.status[i]) return std::nullopt;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = pose.orientation[i].toRotationMatrix();
    T.translation() = pose.position[i];
    return T;
  };
  // The rotation used for the force: the last valid pose (so force and pose agree in the file).
  auto rotation_at = [&pose](double t) {
    std::size_t i = at_or_before(pose.t, t);
    while (i > 0 && !pose.status[i]) --i;
    return pose.orientation[i].toRotationMatrix();
  };

  const auto epoch = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
  epoch_ = epoch;
  RdtPeerOptions ro;
  ro.counts_per_force = cal.counts_per_force;
  ro.counts_per_torque = cal.counts_per_torque;
  ro.epoch = epoch;
  ft_ = std::make_unique<RdtSensorPeer>(ro, [&wrench, cal, rotation_at](double t) {
    if (t < 0) return std::array<double, 6>{};  // before the exam: the probe is held in the air
    const std::size_t i = at_or_before(wrench.t, t);
    const Eigen::Matrix3d R_wp = rotation_at(t);
    const Eigen::Matrix3d R_ps = cal.sensor_to_probe.linear();
    const Eigen::Vector3d p_ps = cal.sensor_to_probe.translation();
    // Inverse of the recorder's calibration (calibration.h), with the load sign of a Net F/T.
    const Eigen::Vector3d f_probe = R_wp.transpose() * wrench.force[i];
    const Eigen::Vector3d tau_probe = R_wp.transpose() * wrench.torque[i];
    const Eigen::Vector3d f_s = -(R_ps.transpose() * f_probe);
    const Eigen::Vector3d tau_s = -(R_ps.transpose() * (tau_probe - p_ps.cross(f_probe)));
    return std::array<double, 6>{f_s.x(), f_s.y(), f_s.z(), tau_s.x(), tau_s.y(), tau_s.z()};
  });
  IgtlPeerOptions io;
  io.pose_rate_hz = exam_.session.metadata["configuration"].value("pose_rate_hz", 120.0);
  io.image_rate_hz = o.images ? o.image_rate_hz : 0.0;
  io.image_width = o.image_width;
  io.image_height = o.image_height;
  io.image_spacing_mm = impl_->bmode ? impl_->bmode->spacing_x_m() * 1000.0 : 0.2;
  io.epoch = epoch;
  const Eigen::Isometry3d phantom_to_tracker = cal.tracker_to_phantom.inverse();
  Impl* impl = impl_.get();
  igtl_ = std::make_unique<IgtlServerPeer>(
      io,
      [probe_at, phantom_to_tracker, cal](double t) -> std::optional<Eigen::Isometry3d> {
        const auto T = probe_at(t);
        if (!T) return std::nullopt;
        return phantom_to_tracker * *T * cal.marker_to_probe;
      },
      [impl, probe_at, rotation_at, &pose](double t, std::uint64_t k, std::uint8_t* pixels) {
        // Render at the last valid tracked pose (the image exists even while the tracker blinks).
        std::size_t i = at_or_before(pose.t, t);
        while (i > 0 && !pose.status[i]) --i;
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() = rotation_at(t);
        T.translation() = pose.position[i];
        impl->bmode->render(T, k, impl->frame);
        for (int r = 0; r < impl->frame.rows; ++r)
          std::memcpy(pixels + r * impl->frame.cols, impl->frame.ptr(r), static_cast<std::size_t>(impl->frame.cols));
      });
  (void)probe_at;
}

SimulatedRig::~SimulatedRig() {
  if (igtl_) igtl_->stop();
  if (ft_) ft_->stop();
}

void configure_for_rig(RecorderOptions& o, const SimulatedRig& rig) {
  o.calibration = rig.calibration();
  o.netft = NetFtOptions{};
  o.netft->host = "127.0.0.1";
  o.netft->port = rig.ft_port();
  o.igtl = IgtlOptions{};
  o.igtl->port = rig.igtl_port();
  o.igtl->record_images = true;
  o.scripted_narration = rig.narration();
  o.scripted_epoch = rig.epoch();
  o.narration_from_stdin = false;
  const double lead = std::chrono::duration<double>(rig.epoch() - std::chrono::steady_clock::now()).count();
  if (o.duration_s <= 0) o.duration_s = rig.duration_s() + std::max(0.0, lead) + 0.2;
  o.configuration = {{"tool", "record-freehand"}, {"ft", "simulated Net F/T (loopback RDT)"},
                     {"tracker", "simulated PLUS server (loopback OpenIGTLink)"}, {"probe_name", o.igtl->probe_name},
                     {"images", "simulated B-mode over OpenIGTLink"}, {"simulate", true},
                     {"exam", rig.exam().session.metadata.at("configuration")}};
}

std::vector<std::pair<double, std::string>> SimulatedRig::narration() const {
  std::vector<std::pair<double, std::string>> lines;
  for (const auto& a : exam_.session.annotations) {
    lines.emplace_back(a.t_start, a.organ + " " + a.plane + ": " + a.text);
    lines.emplace_back(a.t_end, "end");
  }
  return lines;
}

}  // namespace robus::bench
