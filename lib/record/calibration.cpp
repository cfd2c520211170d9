#include "record/calibration.h"

#include <cmath>

#include "core/errors.h"
#include "io/json_schema.h"

namespace robus::record {

nlohmann::json row_major(const Eigen::Matrix4d& m) {
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) a.push_back(m(r, c));
  return a;
}

Eigen::Isometry3d isometry_from_row_major(const nlohmann::json& v, const std::string& what, const std::string& path) {
  if (!v.is_array() || v.size() != 16) throw InputError(path, what + ": needs 16 numbers (row-major 4x4)");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = v[static_cast<std::size_t>(r * 4 + c)].get<double>();
  if (!m.allFinite()) throw InputError(path, what + ": not finite");
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-4 || R.determinant() < 0)
    throw InputError(path, what + ": the rotation part is not a rotation (orthonormal, det +1)");
  if (std::abs(m(3, 0)) + std::abs(m(3, 1)) + std::abs(m(3, 2)) + std::abs(m(3, 3) - 1.0) > 1e-9)
    throw InputError(path, what + ": last row must be 0 0 0 1");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  // Re-orthonormalise so accumulated rounding of a written file cannot break quaternions.
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = m.topRightCorner<3, 1>();
  return T;
}

Calibration calibration_from_json(const nlohmann::json& doc, const std::string& path) {
  io::validate_input_json(doc, "freehand-calibration", path);
  Calibration c;
  if (doc.contains("marker_to_probe")) c.marker_to_probe = isometry_from_row_major(doc["marker_to_probe"], "marker_to_probe", path);
  if (doc.contains("sensor_to_probe")) c.sensor_to_probe = isometry_from_row_major(doc["sensor_to_probe"], "sensor_to_probe", path);
  if (doc.contains("tracker_to_phantom"))
    c.tracker_to_phantom = isometry_from_row_major(doc["tracker_to_phantom"], "tracker_to_phantom", path);
  if (doc.contains("image_to_probe")) {
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) m(r, k) = doc["image_to_probe"][static_cast<std::size_t>(r * 4 + k)].get<double>();
    c.image_to_probe = m;
  }
  if (doc.contains("pixel_spacing_m")) {
    c.spacing_x_m = doc["pixel_spacing_m"][0].get<double>();
    c.spacing_y_m = doc["pixel_spacing_m"][1].get<double>();
  }
  if (doc.contains("ft")) {
    const auto& ft = doc["ft"];
    c.counts_per_force = ft.value("counts_per_force", c.counts_per_force);
    c.counts_per_torque = ft.value("counts_per_torque", c.counts_per_torque);
    if (ft.contains("reading"))
      c.force_sign = ft["reading"].get<std::string>() == "load_on_sensor" ? -1.0 : 1.0;
  }
  if (doc.contains("tracker_units_m")) c.tracker_units_m = doc["tracker_units_m"].get<double>();
  return c;
}

Calibration read_calibration(const std::string& path) { return calibration_from_json(io::read_json_file(path), path); }

nlohmann::json Calibration::to_json() const {
  nlohmann::json j;
  j["marker_to_probe"] = row_major(marker_to_probe.matrix());
  j["sensor_to_probe"] = row_major(sensor_to_probe.matrix());
  j["tracker_to_phantom"] = row_major(tracker_to_phantom.matrix());
  if (image_to_probe) j["image_to_probe"] = row_major(*image_to_probe);
  if (spacing_x_m > 0) j["pixel_spacing_m"] = {spacing_x_m, spacing_y_m};
  j["ft"] = {{"counts_per_force", counts_per_force}, {"counts_per_torque", counts_per_torque}};
  if (force_sign) j["ft"]["reading"] = *force_sign < 0 ? "load_on_sensor" : "force_on_environment";
  j["tracker_units_m"] = tracker_units_m;
  return j;
}

}  // namespace robus::record
