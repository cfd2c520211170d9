#pragma once
// Reading the numeric sections of a configuration JSON (the scan configuration and the
// sections other layers add to it, e.g. the simulated bench's "sim"): the schema has already
// checked the types; this checks the meaning (finite, positive, non-negative) and names the
// field in the InputError.
#include <Eigen/Geometry>
#include <initializer_list>
#include <string>

#include <nlohmann/json.hpp>

namespace robus::scan {

// One numeric field of a section: its JSON key, where it goes, and what it must be.
struct ConfigField {
  const char* key;
  double* value;
  enum Check { kAny, kPositive, kNonNegative } check = kPositive;
};

class ConfigReader {
 public:
  explicit ConfigReader(const std::string& path) : path_(path) {}
  // Reads each present field of doc[section] (absent section or field: the value is kept).
  void numbers(const nlohmann::json& doc, const char* section, std::initializer_list<ConfigField> fields) const;
  // doc[section][key] as one value per joint of a 7-DOF arm: a number (every joint) or a list
  // of 7 numbers (chain order). Absent section or field: `values` is kept.
  void joint_values(const nlohmann::json& doc, const char* section, const char* key,
                    Eigen::Matrix<double, 7, 1>& values, ConfigField::Check check = ConfigField::kNonNegative) const;
  // {"translation_m": [x, y, z], "rotation_wxyz": [w, x, y, z]} (a unit quaternion).
  Eigen::Isometry3d pose(const nlohmann::json& j, const std::string& name) const;
  [[noreturn]] void fail(const std::string& what) const;

 private:
  void check_value(const std::string& name, double v, ConfigField::Check check) const;

  std::string path_;
};

nlohmann::json pose_json(const Eigen::Isometry3d& pose);

}  // namespace robus::scan
