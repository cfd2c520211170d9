#pragma once
// compare-sessions: the paper's comparison of freehand and robotically acquired images at
// matched poses ("Image Comparisons": the pancreas in the transverse plane and the right lobe
// of the liver in the sagittal plane, imaged at the most similar locations of the freehand
// exam and of the robotic replay; dHash Hamming distances normalised by the distance between
// the two different freehand images; the matching robot image 72.7 % and 66.7 % closer than
// the opposite one). Works on any two sessions: FIRST (e.g. the freehand exam) and SECOND
// (e.g. the robot's replay, another run, another seed).
//
// Pose of a frame: the probe pose interpolated at the frame's time (volume/pose_interpolation.h:
// linear position, shortest-arc slerp, refused across gaps longer than max_gap_s), composed with
// the session's image_to_probe; the position is the image centre, the point
// ((W - 1) / 2 * spacing_x, (H - 1) / 2 * spacing_y, 0) of the image plane, and the orientation
// that of the image frame (probe rotation times the rotation of image_to_probe). Sessions with
// different calibrations thus compare image planes, not probe flanges.
//
// Pose distance of two frames a, b:  d = sqrt(|p_a - p_b|^2 + (rho * theta)^2)  (m), theta the
// angle of the rotation between the two image frames (rad, 0..pi), rho = rotation_scale_m: a
// point rho deep in the image moves by about rho * theta when the probe turns by theta.
//
// Candidates: frames with a pose (interpolation succeeded and the neighbouring samples valid)
// and, when the session has a wrench stream, the probe in contact: |F| (linearly interpolated
// at the frame time) above contact_force_N. A frame outside the wrench stream is not in contact.
//
// Views (at least 2), in order:
//   "ORGAN PLANE"  every candidate frame of FIRST inside an annotation (t_start <= t <= t_end)
//                  whose plane is PLANE and whose organ is ORGAN, against every candidate
//                  frame of SECOND: the pair with the smallest d (ties: the lowest FIRST frame
//                  index, then the lowest SECOND frame index). Names are compared in lower
//                  case with '_' and '-' read as spaces; ORGAN matches an organ it equals, else
//                  organs it is a prefix of or a whole word of ("liver" finds "liver",
//                  "kidney" finds "right_kidney"); a prefix/word naming several different
//                  organs is refused as ambiguous. The last word of the spec is the plane.
//   "t=SECONDS"    FIRST's frame nearest in time (ties: the earlier) and SECOND's candidate
//                  frame nearest to it in d.
//   "frame=INDEX"  that frame of FIRST and SECOND's nearest candidate frame.
// An explicitly given FIRST frame must have a pose; out of contact it is used with a warning.
//
// Images: F_1..F_n (FIRST's frames of the views), S_1..S_n (SECOND's), in that order, their
// 64-bit dHash (image/dhash.h) and the 2n x 2n Hamming matrix. Normalisation: divided by the
// distance between images normalize_i and normalize_j (default F_1, F_2: the paper's "two
// different freehand images"). Reduction of view i: (o - m) / o * 100 with m = d(F_i, S_i) and
// o = d(F_i, S_opposite): for n = 2 the other view's S image; for n > 2 the nearest (Hamming;
// ties: the lowest index) non-matching S image, the strictest choice. Undefined (null) when
// o = 0. paper_pct: 72.7 for a "pancreas transverse" view and 66.7 for a "liver sagittal" view
// (annotation views only), else none.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "image/dhash.h"
#include "io/session.h"

namespace robus::scan {

// One requested view, parsed from its text.
struct ViewSpec {
  enum class Kind { kAnnotation, kTime, kFrame };
  Kind kind = Kind::kAnnotation;
  std::string text;          // as given (the view's label)
  std::string organ, plane;  // kAnnotation, normalised (lower case, '_' '-' -> ' ')
  double t_s = 0.0;          // kTime
  std::size_t frame = 0;     // kFrame
};

// "ORGAN PLANE" (at least two words), "t=SECONDS" or "frame=INDEX". Throws UsageError.
ViewSpec parse_view_spec(const std::string& text);

struct SessionComparisonOptions {
  double rotation_scale_m = 0.05;   // rho of the pose distance (m per rad)
  double contact_force_N = 2.0;     // |F| above this = in contact (sessions with a wrench)
  double max_gap_s = 0.5;           // pose interpolation refuses farther neighbours
  // Normalisation pair, indices into F_1..F_n, S_1..S_n (0-based); default F_1, F_2.
  std::size_t normalize_i = 0, normalize_j = 1;
  nlohmann::json to_json() const;
};

// The image-plane pose of one frame.
struct FramePose {
  std::size_t frame = 0;
  double t_s = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();                  // image centre (m)
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();     // image frame
  bool in_contact = true;
  double force_N = -1.0;            // |F| at the frame time (-1: the session has no wrench)
};

struct PoseDistance {
  double position_m = 0.0;
  double angle_rad = 0.0;
  double metric_m = 0.0;            // sqrt(position^2 + (rho * angle)^2)
};

PoseDistance pose_distance(const FramePose& a, const FramePose& b, double rotation_scale_m);

// The poses of every frame of a session; `valid[i]` false where the pose is refused.
struct SessionFramePoses {
  std::vector<FramePose> frames;
  std::vector<bool> valid;          // a pose exists
  std::size_t candidates() const;   // valid and in contact
  bool candidate(std::size_t i) const { return valid[i] && frames[i].in_contact; }
};
// Throws InputError(path) when the session has no ultrasound or probe_pose stream.
SessionFramePoses frame_poses(const io::Session& session, const std::string& path,
                              const SessionComparisonOptions& options);

struct ComparedView {
  ViewSpec spec;
  std::string organ, plane;                 // as annotated in FIRST (annotation views)
  std::vector<io::Annotation> annotations;  // FIRST's annotations of the view
  FramePose first, second;
  PoseDistance distance;
  std::size_t first_candidates = 0;         // FIRST frames considered (1 for t= / frame=)
  std::size_t second_candidates = 0;
};

struct ViewReduction {
  std::size_t matching = 0, opposite = 0;   // indices of S images in the image list
  int matching_bits = 0, opposite_bits = 0; // Hamming from F_i
  std::optional<double> reduction_pct;      // (o - m) / o * 100; none when o = 0
  std::optional<double> paper_pct;
  bool matching_closer() const { return matching_bits < opposite_bits; }
};

struct SessionComparison {
  std::vector<ComparedView> views;
  std::vector<std::string> image_ids;       // "F1".."Fn", "S1".."Sn"
  std::vector<image::Hash64> hashes;        // in image order
  std::vector<cv::Mat> images;              // CV_8UC1, in image order
  std::vector<int> hamming;                 // 2n x 2n, row-major (bits)
  std::size_t normalize_i = 0, normalize_j = 1;
  int normalization_bits = 0;
  std::vector<double> normalized;           // hamming / normalization_bits
  std::vector<ViewReduction> reductions;    // per view
  std::size_t first_frames = 0, second_frames = 0;
  std::size_t first_candidates = 0, second_candidates = 0;
  std::size_t size() const { return image_ids.size(); }
  double normalized_at(std::size_t i, std::size_t j) const { return normalized[i * size() + j]; }
  int hamming_at(std::size_t i, std::size_t j) const { return hamming[i * size() + j]; }
  // The compare-sessions document without inputs and provenance (schemas/compare-sessions.schema.json).
  nlohmann::json to_json(const SessionComparisonOptions& options) const;
  // One line: per view the frames, the pose distance and the reduction.
  std::string summary() const;
};

// The comparison. Pixels come from the sessions, or, when a session was read with
// skip_pixels, from its file (`*_path`, which also names the session in errors).
// InputError (exit 2): a session without ultrasound or probe_pose, no annotation of FIRST
// matching a view (the message lists FIRST's annotations), a view without candidate frames, a
// frame index or time out of range, fewer than 2 views, a normalisation pair out of range or
// with the same dHash (0 bits).
SessionComparison compare_sessions(const io::Session& first, const std::string& first_path,
                                   const io::Session& second, const std::string& second_path,
                                   const std::vector<ViewSpec>& views, const SessionComparisonOptions& options);

// The paper's figure: left the 2 x n grid of the images (top FIRST, bottom SECOND) labelled
// with view, frame, time and pose distance; right the normalised matrix as a heat map with
// its values; below, the reductions. BGR.
cv::Mat render_comparison(const SessionComparison& comparison, const std::string& first_name,
                          const std::string& second_name);

}  // namespace robus::scan
