#pragma once
// trim-scan: condense an expert's full freehand scan into a survey reference (the paper's
// "Freehand Baseline Scan": 362 s -> 172 s, 27.3 m -> 3.03 m).
//  1. Transitions go: only the annotated areas of interest are kept.
//  2. Redundant sections go: the annotated time is cut into sections of `section_s`; a section
//     is redundant when most (`redundant_fraction`) of its in-contact poses re-visit a pose of an
//     earlier kept section (position within `position_tolerance_m`, orientation within
//     `angle_tolerance_rad`, at least `min_revisit_gap_s` earlier) *and* the images there are
//     alike (dHash distance <= `dhash_threshold` bits; without images the pose test alone decides).
//  3. The kept sections are joined into one time-continuous, replayable session: consecutive
//     kept sections stay as recorded; between separated ones a bridge lifts the probe off along
//     its z (the face normal, away from the tissue), moves it on an arc through the air and approaches the next section's first pose (force
//     ramped to zero and back), so a replay never drags the probe across the skin.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "image/dhash.h"
#include "io/session.h"

namespace robus::scan {

struct TrimOptions {
  double section_s = 1.0;                  // length of the sections judged for redundancy
  double contact_force_N = 2.0;            // |F| above this = the probe is on the skin
  double position_tolerance_m = 0.006;     // "similar pose": face centres this close ...
  double angle_tolerance_rad = 0.1745;     // ... and orientations within 10 degrees
  int dhash_threshold = 14;                // "similar images": dHash Hamming distance (of 64 bits)
  double redundant_fraction = 0.8;         // share of a section's in-contact poses that must re-visit
  double min_revisit_gap_s = 3.0;          // a re-visit is at least this much later (not the same pass)
  double min_contact_fraction = 0.3;       // sections with less contact are dropped (probe in the air)
  double fill_gap_s = 3.0;                 // a redundant run this short between two kept sections of
                                           // one area is kept: cheaper than a lift-off bridge
  double lift_height_m = 0.04;             // bridge: lift-off along the probe's z (the face may be
                                           // ~2 cm deep in soft tissue at 15-20 N: 2 cm of air)
  double lift_duration_s = 1.0;            // bridge: lift-off and approach each take this long
  double travel_speed_m_s = 0.03;          // bridge: speed through the air (at least lift_duration_s)
  double travel_turn_rate_rad_s = 0.2;     // bridge: the probe turns (e.g. sagittal -> transverse) no faster
                                           // (at 0.5 rad/s the simulated Panda's wrist could not follow the
                                           // turn on the flank in execute-scan's replay)
  nlohmann::json to_json() const;
};

struct Section {
  double t_start_s = 0.0, t_end_s = 0.0;   // in the full session
  double trimmed_t_start_s = -1.0;         // in the trimmed session (kept sections)
  std::string kind;                        // "scan", "transition", "redundant", "no_contact", "bridge"
  std::string organ, plane;
  std::string reason;
  double matched_t_s = -1.0;               // redundant: the earlier kept time it re-images
  double matched_distance_m = 0.0, matched_dhash = -1.0;
};

struct OrganCoverage {
  std::string organ, plane;
  double t_start_s = 0.0, t_end_s = 0.0;
  double kept_time_s = 0.0;
  double covered_fraction = 0.0;           // of the annotation's in-contact poses, within tolerance of a kept pose
};

struct TrimResult {
  // The trimmed session. Its ultrasound frames carry pixels only when the input session's were
  // loaded; `frame_sources` says which input frame each trimmed frame is, so a tool can copy the
  // frames from the input file one batch at a time (io::frames_from_session).
  io::Session trimmed;
  std::vector<std::size_t> frame_sources;
  std::vector<Section> kept, removed, bridges;
  std::vector<OrganCoverage> coverage;
  double full_time_s = 0.0, trimmed_time_s = 0.0, scan_time_s = 0.0;
  double full_distance_m = 0.0, trimmed_distance_m = 0.0, bridge_distance_m = 0.0;
  double full_contact_distance_m = 0.0, trimmed_contact_distance_m = 0.0;
  double full_distance_smoothed_m = 0.0, trimmed_distance_smoothed_m = 0.0;
  double scan_distance_smoothed_m = 0.0;   // the kept sections alone (no bridges)
  nlohmann::json report() const;           // the trim-report document (without provenance)
};

// `annotations` replaces the session's own when non-empty. `frame_hashes` is the dHash of every
// ultrasound frame of the session (image::hash_sources streams them from the file, so a long
// session's pixels need not be loaded); empty: the session's loaded pixels are hashed, and without
// pixels the pose test alone decides. Throws InputError(path) when the session lacks pose/wrench,
// has no annotated areas of interest, or the hashes do not match its frames.
TrimResult trim_scan(const io::Session& session, const std::vector<io::Annotation>& annotations,
                     const TrimOptions& options, const std::string& path,
                     const std::vector<image::Hash64>& frame_hashes = {});

// Path length of the valid pose track (consecutive valid samples less than 0.1 s apart); with
// `contact_only`, only steps where the interpolated |F| exceeds `contact_force_N`.
double path_length(const io::PoseStream& pose, const io::WrenchStream* wrench = nullptr, double contact_force_N = 0.0);

// Path length of the probe's travel: the valid positions averaged over bins of `bin_s` (tracker
// noise summed at 120 Hz adds ~5 cm/s to the raw length; 0.25 s bins take it below 4 mm/s).
double smoothed_path_length(const io::PoseStream& pose, double bin_s = 0.25);

// Annotations JSON (schemas/annotations.schema.json): {"annotations": [{t_start, t_end, organ, plane, text}]}.
std::vector<io::Annotation> read_annotations(const std::string& path);

}  // namespace robus::scan
