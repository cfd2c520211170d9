#pragma once
// Which files of a session directory (docs/sessions.md) are there: the fixed file names of the
// replay and the autonomous sessions, the tool and the make target that make each, and the
// inventory of one directory against them.
#include <string>
#include <vector>

namespace robus::report {

// One file of the session layout.
struct LayoutFile {
  std::string name;        // file name inside the session directory, e.g. "pod.json"
  std::string experiment;  // "replay" or "autonomous"
  std::string stage;       // what it is for the report, e.g. "POD of the expert's force"
  std::string made_by;     // the tool (and its arguments) that writes it
  bool phantom_only = false;  // made from the phantom's truth (a lab session has none)
  bool optional = false;      // made by some sessions only (the stereo front end): never "missing"
};

// Every file of docs/sessions.md the report reads (in the order the page uses them).
const std::vector<LayoutFile>& layout_files();

struct MissingFile {
  LayoutFile file;
  std::string make_command;  // e.g. "make -f Makefile.pipeline out/s1/replay/pod.json"
};

// A session directory against the layout.
struct SessionInventory {
  std::string dir;
  bool replay = false;      // some file of the replay session is there
  bool autonomous = false;  // some file of the autonomous session is there
  std::vector<std::string> present;     // layout file names found, layout order
  std::vector<MissingFile> missing;     // files of the session's experiments that are not there

  bool has(const std::string& name) const;
  std::string path(const std::string& name) const;  // dir/name (whether or not it exists)
  // The missing entries among `names` (for a section's "missing" box).
  std::vector<MissingFile> missing_of(const std::vector<std::string>& names) const;
};

// Throws InputError(dir, ...) when `dir` does not exist, is not a directory, or holds no file of
// the layout at all.
SessionInventory take_inventory(const std::string& dir);

}  // namespace robus::report
