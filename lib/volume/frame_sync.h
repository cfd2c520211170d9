#pragma once
// sync-frames: image timestamps are the master clock; every pose stream is interpolated to
// each image time (+ a known temporal offset) and frames without a usable pose are flagged.
#include <string>

#include <nlohmann/json.hpp>

#include "io/session.h"
#include "volume/pose_interpolation.h"
#include "volume/tracked_frames.h"

namespace robus::volume {

struct FrameSyncOptions {
  // Pose time = image time + time_offset_s (s). Positive when the tracker clock runs ahead of
  // the image clock by that much.
  double time_offset_s = 0.0;
  double max_gap_s = 0.5;  // refuse a frame whose neighbouring poses are farther than this
};

struct FrameSyncResult {
  TrackedFrames frames;     // one pose per image, flagged where not usable
  std::size_t frames_total = 0;
  std::size_t frames_valid = 0;
  std::size_t out_of_range = 0, gap = 0, invalid_neighbour = 0, image_invalid = 0;
  nlohmann::json to_json() const;
};

// From a session: probe_pose (any rate) interpolated to the ultrasound times.
FrameSyncResult sync_session(const io::Session& session, const std::string& path, const FrameSyncOptions& options);

// From a PLUS sequence: every per-frame transform stream re-interpolated to image time +
// offset, using the frames' own timestamps as sample times (offset 0 keeps each recorded pose).
FrameSyncResult sync_sequence(const TrackedFrames& frames, const FrameSyncOptions& options);

// Back to a session for HDF5 output: probe pose in `reference` (a frame of the tracked
// frames), ImageToProbe as the ultrasound calibration. InputError when the chain is missing.
io::Session session_from_tracked(const TrackedFrames& frames, const std::string& reference);

// sync-frames' .h5 output from a session: `session` (the input as read from the file `input`, its
// pixels skipped: io::SessionRequirements::skip_pixels) with its probe pose replaced by the one per image of `sync`
// (sync_session's result, in the input's pose frame), its ultrasound calibration, wrench,
// annotations and metadata kept bit for bit, and `frame_sync` added as /metadata/frame_sync. The
// images are copied from `input` `frames_per_read` at a time (io::frames_from_session) into the
// session written frame by frame (io::SessionWriter), so memory does not grow with the session's
// length. Atomic: nothing at `output` unless the whole session was written.
void write_synced_session(const io::Session& session, const std::string& input, const FrameSyncResult& sync,
                          const nlohmann::json& frame_sync, const std::string& output, bool force,
                          std::size_t frames_per_read = 64);

}  // namespace robus::volume
