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

void TrackingStatistics::add(const control::RobotData& data, const control::TaskSpecification& spec,
                             const ReferenceSample& ref, const Vector3d& f_s, const Vector3d& desired_force,
                             const Vector3d& n_b, const PhantomFrame& frame, double force_cap_N) {
  const Vector3d e_p = frame.R_pb * (spec.omega_m.topLeftCorner<3, 3>() * (data.position - frame.B * ref.position));
  const Vector3d e_r =
      frame.R_pb * control::rotation_error(data.rotation, frame.R_bp * ref.orientation.toRotationMatrix());
  for (int i = 0; i < 3; ++i) {
    err_pos_[i].push_back(static_cast<float>(std::abs(e_p[i])));
    err_ori_[i].push_back(static_cast<float>(std::abs(e_r[i]) * 180.0 / M_PI));
  }
  if (spec.in_contact && ref.contact) {
    const Matrix3d of = spec.omega_f.topLeftCorner<3, 3>();
    const Vector3d e_f = frame.R_pb * (of * (f_s - desired_force));
    const Vector3d e_n = frame.R_pb * (of * (f_s - std::min(ref.force_N, force_cap_N) * n_b));
    for (int i = 0; i < 3; ++i) {
      err_force_[i].push_back(static_cast<float>(std::abs(e_f[i])));
      err_nominal_[i].push_back(static_cast<float>(std::abs(e_n[i])));
    }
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
