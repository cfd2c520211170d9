#include "report/session_inputs.h"

#include <vector>

#include "core/errors.h"
#include "io/hdf5_util.h"
#include "io/json_schema.h"
#include "io/mesh_io.h"

namespace robus::report {

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

nlohmann::json h5_provenance(const std::string& path) {
  const H5::H5File file = io::h5::open_read(path);
  if (!io::h5::has_attr(file, "provenance")) return nullptr;
  const std::string text = io::h5::get_attr_string(file, "provenance", path, "/");
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    throw InputError(path, "root attribute provenance is not JSON");
  }
}

nlohmann::json ply_provenance(const std::vector<std::string>& comments) {
  for (const auto& c : comments) {
    const std::string key = "provenance ";
    if (c.compare(0, key.size(), key) != 0) continue;
    try {
      return nlohmann::json::parse(c.substr(key.size()));
    } catch (const nlohmann::json::exception&) {
      return nullptr;
    }
  }
  return nullptr;
}

}  // namespace

const nlohmann::json* SessionInputs::doc(const std::string& name) const {
  const auto it = json.find(name);
  return it == json.end() ? nullptr : &it->second;
}

std::string schema_of(const std::string& name) {
  static const std::map<std::string, std::string> fixed = {
      {"pod.json", "pod-summary"},         {"trim.json", "trim-report"},
      {"replay.json", "scan-summary"},     {"scan-under-rib.json", "scan-summary"},
      {"scan-soft-tissue.json", "scan-summary"}, {"mesh-report.json", "cloud2mesh-report"},
      {"sagittal.json", "path"},           {"under-rib.json", "path"},
      {"soft-tissue.json", "path"},        {"ribs.json", "ribs"},
      {"rib-error.json", "rib-error"},     {"soft-tissue-clearance.json", "rib-clearance"},
      {"shadow-under-rib.json", "shadow-report"}, {"shadow-soft-tissue.json", "shadow-report"},
      {"compare.json", "compare-sessions"}, {"mesh-error.json", "mesh-error"},
      {"stereo/calibration.json", "stereo-calibration"}, {"stereo/stereo-error.json", "stereo-error"},
      {"stereo/hand-eye.json", "hand-eye"},   {"stereo/registration.json", "camera-registration"}};
  const auto it = fixed.find(name);
  if (it != fixed.end()) return it->second;
  if (ends_with(name, "-lesion.json")) return "segment-lesion-report";
  return "";
}

SessionInputs read_inputs(const SessionInventory& inventory) {
  SessionInputs in;
  in.inventory = inventory;
  for (const auto& name : inventory.present) {
    const std::string path = inventory.path(name);
    nlohmann::json provenance = nullptr;
    if (ends_with(name, ".json")) {
      nlohmann::json doc = io::read_json_file(path);
      if (!doc.is_object()) throw InputError(path, "is not a JSON object");
      const std::string schema = schema_of(name);
      if (!schema.empty()) io::validate_input_json(doc, schema, path);
      if (doc.contains("provenance")) provenance = doc["provenance"];
      in.json[name] = std::move(doc);
    } else if (ends_with(name, ".h5")) {
      provenance = h5_provenance(path);
    } else if (ends_with(name, ".ply")) {
      std::vector<std::string> comments;
      in.mesh = io::read_mesh_ply(path, &comments);
      io::validate_mesh(path, *in.mesh);
      provenance = ply_provenance(comments);
    }
    in.provenance.push_back({{"file", name}, {"provenance", provenance}});
  }
  return in;
}

}  // namespace robus::report
