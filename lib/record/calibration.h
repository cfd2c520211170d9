#pragma once
// The freehand rig's calibration (schemas/freehand-calibration.schema.json): where the tracked
// marker and the F/T sensor sit on the probe, where the tracker sits in the phantom frame, and
// the image-to-probe calibration. It turns raw readings into the probe pose and the contact
// force in the phantom frame:
//   T_phantom_probe = T_phantom_tracker * T_tracker_marker * inverse(T_probe_marker)
//   f_tissue        = R_phantom_probe * R_probe_sensor * (sign * f_sensor)
//   tau_face        = R_phantom_probe * (R_probe_sensor * sign * tau_sensor + p_probe_sensor x f_probe)
// "X_to_probe" is the transform that maps X-frame coordinates into probe coordinates (T_probe_X).
// sign is -1 for a sensor reporting the load on itself (ATI Net F/T: the tissue pushes the probe,
// the probe pushes the sensor) and +1 for one that reports the force on the environment (the SAI
// driver's Redis keys are already negated).
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace robus::record {

struct Calibration {
  Eigen::Isometry3d marker_to_probe = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d sensor_to_probe = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d tracker_to_phantom = Eigen::Isometry3d::Identity();
  std::optional<Eigen::Matrix4d> image_to_probe;
  double spacing_x_m = 0.0, spacing_y_m = 0.0;   // 0 = take the device's
  double counts_per_force = 1000000.0;           // Net F/T counts per N
  double counts_per_torque = 1000000.0;          // counts per N m
  std::optional<double> force_sign;              // override the source's convention
  double tracker_units_m = 0.001;                // OpenIGTLink/PLUS translations are in mm

  nlohmann::json to_json() const;
};

// Parses and validates (schema + rigid transforms). InputError naming `path` when wrong.
Calibration calibration_from_json(const nlohmann::json& doc, const std::string& path);
Calibration read_calibration(const std::string& path);

// 16 numbers, row-major, a rigid transform (orthonormal rotation, last row 0 0 0 1).
Eigen::Isometry3d isometry_from_row_major(const nlohmann::json& values, const std::string& what,
                                          const std::string& path);
nlohmann::json row_major(const Eigen::Matrix4d& m);

}  // namespace robus::record
