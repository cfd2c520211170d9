#pragma once
// The figures of a session (report.json's "figures"): every number the report shows, each with
// the paper's value beside it where the paper gives one (Piedra, Jeffrey, Khatib, results
// section), in SI units or the unit its name says.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "report/session_inputs.h"

namespace robus::report {

struct Figure {
  std::string name;       // e.g. "force_error_mean_N"
  std::string subject;    // what it is of: "replay", "under-rib", "soft-tissue", "freehand", "transverse", ...
  std::string component;  // "x", "y", "z", "sigma1", ...; "" for a scalar
  double value = 0.0;     // NaN: not available in the source
  std::string unit;       // "N", "m", "deg", "pct", "cm3", "mm", "s", "1"
  std::optional<double> paper;  // the paper's value, same unit
  std::string source;     // the session file it comes from
  std::string note;       // e.g. what the paper's value is exactly
};

nlohmann::json figure_json(const Figure& f);

// The paper's value for (name, subject, component); nullopt where the paper has none.
std::optional<double> paper_value(const std::string& name, const std::string& subject, const std::string& component);

// One view of compare.json, read tolerantly (compare-sessions' layout: views[] with label and
// reductions {reduction_pct, paper_pct}).
struct CompareView {
  std::string label;
  double reduction_pct = 0.0;
  std::optional<double> paper_pct;
  bool matching_closer = false;   // the matching image is nearer than the opposite one
};
std::vector<CompareView> compare_views(const nlohmann::json& compare);

// Every figure of the present files, in page order: POD, trim, tracking per sweep, ribs,
// shadows, clearance, lesions, dHash.
std::vector<Figure> extract_figures(const SessionInputs& inputs);

// The sweeps of a session that have a summary: {subject, summary file, scan file}, page order.
struct Sweep {
  std::string subject;  // "replay", "under-rib", "soft-tissue"
  std::string summary;  // "replay.json"
  std::string scan;     // "replay.h5"
  std::string title;    // "Robotic replay of the trimmed exam"
};
const std::vector<Sweep>& sweeps();

// The volumes: {subject, lesion report, lesion picture, title}.
struct Volume {
  std::string subject;
  std::string report;
  std::string picture;
  std::string title;
};
const std::vector<Volume>& volumes();

}  // namespace robus::report
