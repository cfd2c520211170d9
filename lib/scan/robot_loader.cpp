#include "scan/robot_loader.h"

#include <stdexcept>

#include "core/errors.h"

namespace robus::scan {

namespace {

// urdfdom and the chain checks prefix nothing; a file reader prefixes "PATH: ".
InputError as_input_error(const std::string& source, const std::invalid_argument& e) {
  std::string what = e.what();
  if (what.rfind(source + ": ", 0) == 0) what = what.substr(source.size() + 2);
  return InputError(source, what);
}

}  // namespace

robot::UrdfText read_robot_urdf(const std::string& urdf_path) {
  try {
    return robot::read_urdf(urdf_path);
  } catch (const std::invalid_argument& e) {
    throw as_input_error(urdf_path, e);
  }
}

control::RobotModel load_robot_model(const robot::UrdfText& urdf, const ScanConfig& config) {
  try {
    control::RobotModelOptions options;
    options.tip_link = config.tip_link;
    return control::RobotModel::from_urdf_string(urdf.text, config.tool, options);
  } catch (const std::invalid_argument& e) {
    throw as_input_error(urdf.source, e);
  }
}

control::RobotModel load_robot_model(const std::string& urdf_path, const ScanConfig& config) {
  return load_robot_model(read_robot_urdf(urdf_path), config);
}

}  // namespace robus::scan
