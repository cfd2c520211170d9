#pragma once
// Provenance stamped into every output: which tool, which version, the exact command line,
// and when. The command layer fills the process-wide record before run() starts.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace robus {

struct Provenance {
  std::string tool;
  std::string version;
  std::string command_line;  // shell-quoted argv
  std::string created_utc;   // ISO 8601, e.g. 2026-12-13T18:07:34Z
  // Empty when the same inputs and seed give the same output (wall-clock timings aside, which
  // docs/sessions.md lists); else why not, e.g. a live recording or control in real time. Written
  // as "reproducible": false with "not_reproducible_because".
  std::string not_reproducible_because;

  nlohmann::json to_json() const;
  static Provenance from_json(const nlohmann::json& j);
};

// The process-wide provenance (tool "robus" until a command sets it).
const Provenance& provenance();
void set_provenance(const std::string& tool, const std::vector<std::string>& argv);
// This run's outputs depend on more than its inputs and seed (real time, live data): say why.
void mark_not_reproducible(const std::string& because);

std::string shell_quote(const std::string& arg);
std::string utc_now_iso8601();

}  // namespace robus
