#include "scan/config_reader.h"

#include <cmath>
#include <vector>

#include "core/errors.h"

namespace robus::scan {

void ConfigReader::numbers(const nlohmann::json& doc, const char* section,
                           std::initializer_list<ConfigField> fields) const {
  if (!doc.contains(section)) return;
  const nlohmann::json& s = doc.at(section);
  for (const ConfigField& f : fields) {
    if (!s.contains(f.key)) continue;
    const double v = s.at(f.key).get<double>();
    check_value(std::string(section) + "." + f.key, v, f.check);
    *f.value = v;
  }
}

void ConfigReader::check_value(const std::string& name, double v, ConfigField::Check check) const {
  if (!std::isfinite(v)) fail(name + " is not finite");
  if (check == ConfigField::kPositive && !(v > 0.0)) fail(name + " must be > 0 (got " + std::to_string(v) + ")");
  if (check == ConfigField::kNonNegative && v < 0.0) fail(name + " must be >= 0 (got " + std::to_string(v) + ")");
}

void ConfigReader::joint_values(const nlohmann::json& doc, const char* section, const char* key,
                                Eigen::Matrix<double, 7, 1>& values, ConfigField::Check check) const {
  if (!doc.contains(section) || !doc.at(section).contains(key)) return;
  const nlohmann::json& j = doc.at(section).at(key);
  const std::string name = std::string(section) + "." + key;
  if (j.is_number()) {
    check_value(name, j.get<double>(), check);
    values.setConstant(j.get<double>());
    return;
  }
  if (!j.is_array() || j.size() != 7) fail(name + " must be a number or a list of 7 numbers (one per joint)");
  for (int i = 0; i < 7; ++i) {
    if (!j.at(i).is_number()) fail(name + " must be a number or a list of 7 numbers (one per joint)");
    check_value(name + "[" + std::to_string(i) + "]", j.at(i).get<double>(), check);
    values[i] = j.at(i).get<double>();
  }
}

Eigen::Isometry3d ConfigReader::pose(const nlohmann::json& j, const std::string& name) const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const auto t = j.at("translation_m").get<std::vector<double>>();
  const auto q = j.at("rotation_wxyz").get<std::vector<double>>();
  Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
  const double norm = quat.norm();
  if (!std::isfinite(norm) || std::abs(norm - 1.0) > 1e-3)
    fail(name + ".rotation_wxyz is not a unit quaternion (norm " + std::to_string(norm) + ")");
  T.linear() = quat.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  if (!T.matrix().allFinite()) fail(name + " is not finite");
  return T;
}

void ConfigReader::fail(const std::string& what) const { throw InputError(path_, what); }

nlohmann::json pose_json(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  return {{"translation_m", {T.translation().x(), T.translation().y(), T.translation().z()}},
          {"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}}};
}

}  // namespace robus::scan
