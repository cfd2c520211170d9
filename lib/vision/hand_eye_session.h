#pragma once
// The robot's poses of hand-eye views from a session file (schemas/session.md). A view that names
// its image's time `t` gets the pose of the session's probe_pose stream at that time: position
// interpolated linearly, rotation by shortest-arc slerp between the two neighbouring samples
// (volume/pose_interpolation.h). A view that names a `sample` gets that sample's pose.
// Refused (InputError naming the views file, the view and the session): a time outside the
// recording, a neighbouring sample that is a dropout (status 0) or more than `max_gap_s` away, a
// sample index past the stream or a dropout, a view that gives its own gripper_to_base (one
// source of poses per calibration).
//
// Frames: probe_pose is what the arm recorded of its tool (execute-scan: the probe's face centre
// from the measured joints, through the base's registration into the phantom frame; record-freehand:
// the tracked probe, in the phantom frame). The hand-eye "gripper" is then the stream's `body`
// (probe) and "base" the stream's `frame` (phantom): eye-in-hand gives camera_to_probe, eye-to-hand
// camera_to_phantom.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vision/hand_eye.h"

namespace robus::vision {

struct SessionPoseOptions {
  double max_gap_s = 0.5;      // a neighbouring pose sample farther than this from the view's time refuses it
  double time_offset_s = 0.0;  // pose time = view time + offset (a known lag between camera and arm clocks)
};

struct SessionPoses {
  std::string session;                // the file
  std::string stream = "probe_pose";  // the stream the poses came from
  std::string base_frame;             // the stream's frame ("phantom"): hand-eye's base
  std::string gripper_frame;          // the stream's body ("probe"): hand-eye's gripper
  std::vector<double> pose_t;         // per view: the pose's time (s), the sample's own for a `sample` view
  double t_first = 0.0, t_last = 0.0; // the stream's time span (s)
};

// Fills every view's gripper_to_base from the session's probe_pose stream.
SessionPoses poses_from_session(std::vector<HandEyeView>& views, const std::string& views_path,
                                const std::string& session_path, const SessionPoseOptions& options = {});

// InputError naming the views file when a view has no pose of its own (it names a time or a sample
// and no session was given).
void require_view_poses(const std::vector<HandEyeView>& views, const std::string& views_path);

// {"source": "session", "session", "stream", "base_frame", "gripper_frame", "pose_t_s", "max_gap_s", "time_offset_s"}
nlohmann::json to_json(const SessionPoses& poses, const SessionPoseOptions& options);

}  // namespace robus::vision
