#pragma once
// The robus scan-session file (HDF5), one layout for freehand recordings, simulated exams and
// robot scans. The layout is documented in schemas/session.md; this is its reader and writer.
//
// Every stream has its own time base `t` (s, float64, one value per sample). Poses are in the
// stream's `frame` (normally "phantom", the paper's RAS frame); quaternions are stored in the
// order w, x, y, z.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/provenance.h"

namespace robus::io {

inline constexpr const char* kSessionFormat = "robus-session";
inline constexpr int kSessionVersionMajor = 1;
inline constexpr int kSessionVersionMinor = 0;

struct PoseStream {
  std::vector<double> t;                          // s
  std::vector<Eigen::Vector3d> position;          // m
  std::vector<Eigen::Quaterniond> orientation;    // unit quaternions (stored w, x, y, z)
  std::vector<std::uint8_t> status;               // 1 = valid, 0 = missing or invalid
  std::string frame = "phantom";                  // frame the poses are expressed in
  std::string body = "probe";                     // what is posed
  std::vector<double> t_device;                   // optional: the device's own timestamps (s, NaN = none)
  std::size_t size() const { return t.size(); }
};

struct WrenchStream {
  std::vector<double> t;                 // s
  std::vector<Eigen::Vector3d> force;    // N, force applied by the probe on the tissue
  std::vector<Eigen::Vector3d> torque;   // N m
  std::string frame = "phantom";
  std::vector<double> t_device;          // optional: the device's own timestamps (s, NaN = none)
  std::vector<std::uint32_t> sequence;   // optional: the device's sample counter (e.g. RDT sequence)
  std::size_t size() const { return t.size(); }
};

struct UltrasoundStream {
  std::vector<double> t;               // s
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;    // N x height x width, row-major
  double spacing_x_m = 0.0;            // pixel spacing along image columns (m)
  double spacing_y_m = 0.0;            // along image rows (m)
  // Image-to-probe calibration: maps (column * spacing_x, row * spacing_y, 0, 1) in m to the
  // probe frame (m).
  Eigen::Matrix4d image_to_probe = Eigen::Matrix4d::Identity();
  std::vector<double> t_device;        // optional: the device's own timestamps (s, NaN = none)
  std::size_t size() const { return t.size(); }
  const std::uint8_t* frame(std::size_t i) const {
    return pixels.data() + i * static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  }
};

struct JointStream {
  std::vector<double> t;   // s
  Eigen::MatrixXd q;       // N x dof, rad
  Eigen::MatrixXd dq;      // rad/s
  Eigen::MatrixXd tau;     // N m
  std::size_t size() const { return t.size(); }
};

// Controller commands: any number of named channels, each N x k, sharing one time base.
struct CommandStream {
  std::vector<double> t;
  std::map<std::string, Eigen::MatrixXd> channels;
  std::map<std::string, std::string> units;
  std::size_t size() const { return t.size(); }
};

// A labelled time range of the narration.
struct Annotation {
  double t_start = 0.0;
  double t_end = 0.0;
  std::string organ;   // e.g. "liver"
  std::string plane;   // e.g. "sagittal", "transverse"
  std::string text;    // the narration itself
};

struct Session {
  std::optional<PoseStream> probe_pose;
  std::optional<WrenchStream> wrench;
  std::optional<UltrasoundStream> ultrasound;
  std::optional<JointStream> joint_state;
  std::optional<CommandStream> commands;
  std::vector<Annotation> annotations;
  // Named JSON documents: "calibration", "configuration", ... (provenance is separate).
  std::map<std::string, nlohmann::json> metadata;
  Provenance provenance;   // of the tool that wrote the file
};

// Which streams a reader requires; missing required streams are an InputError that names
// exactly what is missing.
struct SessionRequirements {
  bool probe_pose = false;
  bool wrench = false;
  bool ultrasound = false;
  bool joint_state = false;
  bool commands = false;
  // Skip loading ultrasound pixels (metadata and t still read); use read_frames() later.
  bool skip_pixels = false;
};

// Validate layout and version, then read. Throws InputError(path, ...) on any problem.
Session read_session(const std::string& path, const SessionRequirements& req = {});

// Read selected ultrasound frames (H x W each) without loading the whole stack.
std::vector<std::vector<std::uint8_t>> read_frames(const std::string& path,
                                                   const std::vector<std::size_t>& indices,
                                                   int* width, int* height);

// Frame-by-frame access to a session's ultrasound images (/streams/ultrasound/frames, N x H x W
// uint8) through HDF5 hyperslabs: the file stays open, each read decompresses only the chunks
// of the frames asked for, so memory does not grow with the session's length. Throws
// InputError(path, ...) when the file is not a session or has no frames, or on a read error.
class SessionFrameReader {
 public:
  explicit SessionFrameReader(const std::string& path);
  ~SessionFrameReader();
  SessionFrameReader(const SessionFrameReader&) = delete;
  SessionFrameReader& operator=(const SessionFrameReader&) = delete;

  int width() const { return width_; }
  int height() const { return height_; }
  std::size_t size() const { return frames_; }
  // Frames [first, first + count) into `out` (count x height x width bytes, row-major).
  void read(std::size_t first, std::size_t count, std::uint8_t* out) const;

 private:
  struct Dataset;
  std::string path_;
  std::unique_ptr<Dataset> dataset_;
  int width_ = 0, height_ = 0;
  std::size_t frames_ = 0;
};

// Write atomically (temporary file + rename); refuses to overwrite unless `force`.
// `provenance` of the session is replaced by the current process provenance.
void write_session(const std::string& path, const Session& session, bool force);

// Checks shared by reader and writer: sizes agree, t non-decreasing and finite, quaternions
// unit. Returns "" when fine, else a description of the first problem.
std::string validate(const Session& session);

}  // namespace robus::io
