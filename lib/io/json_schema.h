#pragma once
// JSON documents of robus (configs, results) and their validation against the JSON Schemas in
// schemas/, which are compiled into the library.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace robus::io {

// Names of the embedded schemas ("pod-summary" for schemas/pod-summary.schema.json, ...).
std::vector<std::string> schema_names();

// Validate `doc` against schema `schema_name`. Returns the list of problems, empty when valid.
std::vector<std::string> schema_errors(const nlohmann::json& doc, const std::string& schema_name);

// Throws InputError(path, "does not match schema X: first problems") when invalid (exit 2).
void validate_input_json(const nlohmann::json& doc, const std::string& schema_name,
                         const std::string& path);

// Read and parse a JSON file; InputError naming the file and the parse position on failure.
nlohmann::json read_json_file(const std::string& path);

// Serialise a result: checks it against its own schema first (a mismatch is a robus bug and
// throws RuntimeFailure), then writes atomically or to stdout ("-").
void write_json_output(const std::string& path, const nlohmann::json& doc,
                       const std::string& schema_name, bool force);

}  // namespace robus::io
