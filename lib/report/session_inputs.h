#pragma once
// The JSON documents of a session, read and checked against their schemas, and the provenance
// of every input file the report uses.
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "io/mesh_io.h"
#include "report/session_files.h"

namespace robus::report {

struct SessionInputs {
  SessionInventory inventory;
  std::map<std::string, nlohmann::json> json;  // by file name: every present JSON file, validated
  nlohmann::json provenance = nlohmann::json::array();  // [{file, provenance (null: none)}], layout order
  std::optional<io::TriangleMesh> mesh;                 // mesh.ply, when there

  // The document of `name`; nullptr when the file is not there.
  const nlohmann::json* doc(const std::string& name) const;
};

// The schema a layout JSON file must match ("" for compare.json, read tolerantly).
std::string schema_of(const std::string& file_name);

// Reads every present JSON file (InputError naming the file when it does not parse or match its
// schema) and the provenance of every present file (JSON field, HDF5 root attribute, PLY
// comment; null for pictures).
SessionInputs read_inputs(const SessionInventory& inventory);

}  // namespace robus::report
