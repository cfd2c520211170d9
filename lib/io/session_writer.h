#pragma once
// The session file written stream by stream and sample by sample, so a recording of any length
// is converted holding at most one chunk of each stream in memory. The layout is the one
// schemas/session.md documents (the same datasets, shapes and attributes as io::write_session,
// which is built on this writer); chunking and compression are transparent to every reader.
//
// Use: open, then for each stream begin_*() once and add_*() per sample in time order, write the
// whole-array parts (joints, commands, annotations, metadata) at any point, and commit() last.
// Nothing appears at `path` before commit(): the file is written beside it and renamed
// (core/atomic_output.h), so an interrupted or failed writer leaves no partial session.
//
// Units and frames: t in s (the stream's time base), positions in m, quaternions w, x, y, z,
// forces in N and torques in N m in the stream's frame; frames are row-major uint8 H x W.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/session.h"

namespace robus::io {

struct SessionWriterOptions {
  std::size_t sample_rows_per_chunk = 4096;  // poses, wrenches, time bases: rows per HDF5 chunk
  int sample_deflate_level = 4;          // deflate level of the sample datasets (shuffled first)
  int frame_deflate_level = 4;           // deflate level of the frames (one frame per chunk)
};

// What a stream's optional datasets are: decided when the stream begins.
struct StreamColumns {
  bool device_time = false;   // t_device beside t
  bool sequence = false;      // wrench only: the device's sample counter
};

class SessionWriter {
 public:
  // Refuses an existing `path` unless `force` (UsageError); the file is created beside it.
  SessionWriter(const std::string& path, bool force, const SessionWriterOptions& options = {});
  ~SessionWriter();   // without commit(): removes the partial file
  SessionWriter(const SessionWriter&) = delete;
  SessionWriter& operator=(const SessionWriter&) = delete;

  void begin_probe_pose(const std::string& frame, const std::string& body, const StreamColumns& columns);
  // `valid` false: an INVALID status entry (a dropout); position and orientation are not checked.
  void add_pose(double t, double t_device, const Eigen::Vector3d& position, const Eigen::Quaterniond& orientation,
                bool valid);

  void begin_wrench(const std::string& frame, const StreamColumns& columns);
  void add_wrench(double t, double t_device, std::uint32_t sequence, const Eigen::Vector3d& force,
                  const Eigen::Vector3d& torque);

  // Image geometry: `image_to_probe` maps (column * spacing_x, row * spacing_y, 0, 1) in m to the probe.
  void begin_ultrasound(int width, int height, double spacing_x_m, double spacing_y_m,
                        const Eigen::Matrix4d& image_to_probe, const StreamColumns& columns);
  // One frame of width x height bytes.
  void add_frame(double t, double t_device, const std::uint8_t* pixels);
  // One frame given as the zlib stream of its width x height bytes (zlib's compress(), as the
  // recorder's journal holds it), stored as is (needs frame_deflate_level > 0).
  void add_deflated_frame(double t, double t_device, const std::uint8_t* zlib_stream, std::size_t bytes);

  void write_joint_state(const JointStream& joints);
  void write_commands(const CommandStream& commands);
  void write_annotations(const std::vector<Annotation>& annotations);
  void write_metadata(const std::string& name, const nlohmann::json& document);

  // Samples appended so far.
  std::size_t poses() const;
  std::size_t wrenches() const;
  std::size_t frames() const;

  // Flushes every stream, closes the file and renames it onto `path`.
  void commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The pixels of frame `index` (height x width bytes, row-major), valid until the next call;
// called with increasing indices 0, 1, ... .
using FrameSupplier = std::function<const std::uint8_t*(std::size_t index)>;

// io::write_session with the ultrasound frames taken one at a time from `frames` instead of
// session.ultrasound->pixels (left empty): a long session is written without holding its frames.
void write_session(const std::string& path, const Session& session, bool force, const FrameSupplier& frames);

// Frames `indices` of the session file `path`, read `batch` at a time, as a FrameSupplier
// (its index i gives frame indices[i]): the file stays open (io::SessionFrameReader), and each run
// of consecutive frames in a batch is one read, so at most `batch` frames are held. With `indices`
// empty the file is not opened. InputError naming `path` when the file has no frames or one of
// `indices` is out of range.
FrameSupplier frames_from_session(const std::string& path, std::vector<std::size_t> indices, std::size_t batch = 64);

}  // namespace robus::io
