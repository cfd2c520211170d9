#include "report/session_files.h"

#include <algorithm>
#include <filesystem>

#include "core/errors.h"

namespace fs = std::filesystem;

namespace robus::report {

const std::vector<LayoutFile>& layout_files() {
  static const std::vector<LayoutFile> files = [] {
    std::vector<LayoutFile> f;
    auto add = [&f](const char* name, const char* experiment, const char* stage, const char* made_by,
                    bool phantom_only = false, bool optional = false) {
      f.push_back({name, experiment, stage, made_by, phantom_only, optional});
    };
    add("freehand.h5", "replay", "the expert's freehand exam", "phantom-sim freehand (or record-freehand)");
    add("pod.h5", "replay", "singular values of the contact-force snapshot matrix", "pod-extract freehand.h5");
    add("pod.json", "replay", "mean singular values", "pod-extract freehand.h5 --summary");
    add("trimmed.h5", "replay", "the trimmed survey reference", "trim-scan freehand.h5");
    add("trim.json", "replay", "time and distance reductions of the trim", "trim-scan freehand.h5 --report");
    add("replay.h5", "replay", "the robot's replay scan", "execute-scan --replay trimmed.h5");
    add("replay.json", "replay", "tracking errors of the replay", "execute-scan --replay trimmed.h5 --summary");
    add("compare.json", "replay", "dHash distances at matched poses", "compare-sessions freehand.h5 replay.h5");
    add("compare.png", "replay", "the dHash comparison figure", "compare-sessions freehand.h5 replay.h5");
    add("replay-lesion.json", "replay", "the lesion in the replay's volume", "segment-lesion replay-volume.mha");
    add("replay-lesion.png", "replay", "MPR picture of the replay's lesion", "segment-lesion replay-volume.mha");
    // The stereo front end (VISION=stereo): the rig calibrated, registered, its cloud against the truth.
    add("stereo/calibration.json", "autonomous", "the stereo rig's calibration", "stereo-calibrate", false, true);
    add("stereo/stereo-error.json", "autonomous", "the stereo cloud against the true skin",
        "phantom-sim stereo-error stereo/cloud-camera.pcd", true, true);
    add("stereo/hand-eye.json", "autonomous", "the rig's left camera in the base frame (eye-to-hand)",
        "hand-eye stereo/hand-eye-views.json --setup eye-to-hand", false, true);
    add("stereo/registration.json", "autonomous", "the rig's left camera in the phantom frame",
        "register-camera stereo/hand-eye.json", false, true);
    add("mesh.ply", "autonomous", "the patient's surface", "cloud2mesh cloud.pcd");
    add("mesh-report.json", "autonomous", "mesh topology", "cloud2mesh cloud.pcd --report");
    add("mesh-error.json", "autonomous", "the mesh against the true skin", "phantom-sim mesh-error mesh.ply", true);
    add("sagittal.json", "autonomous", "the sagittal sweep (touched for the ribs)",
        "plan-sweep serpentine --axis sagittal");
    add("ribs.json", "autonomous", "touches and rib boundary", "probe-ribs mesh.ply sagittal.json");
    add("ribs.png", "autonomous", "stiffness map with the rib boundary", "probe-ribs --map");
    add("rib-error.json", "autonomous", "rib boundary error against the true margin", "phantom-sim rib-error ribs.json",
        true);
    add("under-rib.json", "autonomous", "the planned rib boundary sweep", "plan-sweep under-rib mesh.ply ribs.json");
    add("soft-tissue.json", "autonomous", "the planned soft-tissue sweep", "plan-sweep soft-tissue mesh.ply ribs.json");
    add("scan-under-rib.h5", "autonomous", "the rib boundary sweep's scan", "execute-scan under-rib.json");
    add("scan-under-rib.json", "autonomous", "tracking errors of the rib boundary sweep",
        "execute-scan under-rib.json --summary");
    add("scan-soft-tissue.h5", "autonomous", "the soft-tissue sweep's scan", "execute-scan soft-tissue.json");
    add("scan-soft-tissue.json", "autonomous", "tracking errors of the soft-tissue sweep",
        "execute-scan soft-tissue.json --summary");
    add("shadow-under-rib.json", "autonomous", "shadowed share of the rib boundary sweep", "shadow-fraction");
    add("shadow-soft-tissue.json", "autonomous", "shadowed share of the soft-tissue sweep", "shadow-fraction");
    add("soft-tissue-clearance.json", "autonomous", "the soft-tissue sweep's distance to the true boundary",
        "rib-clearance soft-tissue.json --truth truth.json", true);
    add("scan-under-rib-lesion.json", "autonomous", "the lesion in the rib boundary sweep's volume",
        "segment-lesion scan-under-rib-volume.mha");
    add("scan-under-rib-lesion.png", "autonomous", "MPR picture of that lesion", "segment-lesion --picture");
    add("scan-soft-tissue-lesion.json", "autonomous", "the lesion in the soft-tissue sweep's volume",
        "segment-lesion scan-soft-tissue-volume.mha");
    add("scan-soft-tissue-lesion.png", "autonomous", "MPR picture of that lesion", "segment-lesion --picture");
    return f;
  }();
  return files;
}

bool SessionInventory::has(const std::string& name) const {
  return std::find(present.begin(), present.end(), name) != present.end();
}

std::string SessionInventory::path(const std::string& name) const { return (fs::path(dir) / name).string(); }

std::vector<MissingFile> SessionInventory::missing_of(const std::vector<std::string>& names) const {
  std::vector<MissingFile> out;
  for (const auto& m : missing)
    if (std::find(names.begin(), names.end(), m.file.name) != names.end()) out.push_back(m);
  return out;
}

SessionInventory take_inventory(const std::string& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw InputError(dir, "session directory does not exist");
  if (!fs::is_directory(dir, ec)) throw InputError(dir, "is not a directory (give a session directory)");
  SessionInventory inv;
  inv.dir = dir;
  for (const auto& f : layout_files()) {
    if (!fs::is_regular_file(fs::path(dir) / f.name, ec)) continue;
    inv.present.push_back(f.name);
    (f.experiment == "replay" ? inv.replay : inv.autonomous) = true;
  }
  if (inv.present.empty())
    throw InputError(dir, "holds no file of a robus session (docs/sessions.md: e.g. freehand.h5, replay.h5, "
                          "mesh.ply, scan-soft-tissue.h5)");
  // A session of Makefile.pipeline is OUT/replay or OUT/autonomous: its missing files are make
  // targets with that OUT. Any other directory gets the tool that makes the file.
  const fs::path session = fs::path(dir).lexically_normal();
  const fs::path leaf = session.filename().empty() ? session.parent_path().filename() : session.filename();
  const fs::path out = session.filename().empty() ? session.parent_path().parent_path() : session.parent_path();
  const bool make_session = leaf == "replay" || leaf == "autonomous";
  for (const auto& f : layout_files()) {
    if (inv.has(f.name) || f.optional) continue;
    if ((f.experiment == "replay" && !inv.replay) || (f.experiment == "autonomous" && !inv.autonomous)) continue;
    const std::string out_dir = out.empty() ? "." : out.string();
    inv.missing.push_back({f, make_session ? "make -f Makefile.pipeline OUT=" + out_dir + " " + inv.path(f.name)
                                           : std::string(f.made_by)});
  }
  return inv;
}

}  // namespace robus::report
