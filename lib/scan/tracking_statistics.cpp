#include "scan/tracking_statistics.h"

#include <algorithm>
#include <cmath>

namespace robus::scan {

using Eigen::Matrix3d;
using Eigen::Vector3d;

void TrackingStatistics::reserve(std::size_t n) {
  for (int i = 0; i < 3; ++i)
    for (auto* v : {&err_pos_[i], &err_ori_[i], &err_force_[i], &err_nominal_[i]}) v->reserve(n);
}

TrackingErrors tracking_errors(const control::RobotData& data, const control::TaskSpecification& spec,
                               const ReferenceSample& ref, const Vector3d& f_s, const Vector3d& desired_force,
                               const Vector3d& n_b, const PhantomFrame& frame, double force_cap_N) {
  TrackingErrors e;
  e.position_m = frame.R_pb * (spec.omega_m.topLeftCorner<3, 3>() * (data.position - frame.B * ref.position));
  e.orientation_deg =
      frame.R_pb * control::rotation_error(data.rotation, frame.R_bp * ref.orientation.toRotationMatrix()) *
      (180.0 / M_PI);
  e.in_contact = spec.in_contact && ref.contact;
  if (e.in_contact) {
    const Matrix3d of = spec.omega_f.topLeftCorner<3, 3>();
    e.force_N = frame.R_pb * (of * (f_s - desired_force));
    e.force_nominal_N = frame.R_pb * (of * (f_s - std::min(ref.force_N, force_cap_N) * n_b));
  }
  return e;
}

void TrackingStatistics::add(const TrackingErrors& e) {
  for (int i = 0; i < 3; ++i) {
    err_pos_[i].push_back(static_cast<float>(std::abs(e.position_m[i])));
    err_ori_[i].push_back(static_cast<float>(std::abs(e.orientation_deg[i])));
  }
  if (!e.in_contact) return;
  for (int i = 0; i < 3; ++i) {
    err_force_[i].push_back(static_cast<float>(std::abs(e.force_N[i])));
    err_nominal_[i].push_back(static_cast<float>(std::abs(e.force_nominal_N[i])));
  }
}

void TrackingStatistics::finish(AxisStatistics& position_m, AxisStatistics& orientation_deg, AxisStatistics& force_N,
                                AxisStatistics& force_nominal_N) {
  finish_statistics(err_pos_, position_m);
  finish_statistics(err_ori_, orientation_deg);
  finish_statistics(err_force_, force_N);
  finish_statistics(err_nominal_, force_nominal_N);
}

void finish_statistics(std::vector<float>* abs_values, AxisStatistics& s) {
  for (int i = 0; i < 3; ++i) {
    auto& v = abs_values[i];
    s.samples = v.size();
    if (v.empty()) continue;
    double sum = 0.0;
    for (float x : v) sum += x;
    s.mean[i] = sum / static_cast<double>(v.size());
    const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * v.size())) - 1);
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    s.p95[i] = v[k];
  }
}

}  // namespace robus::scan
