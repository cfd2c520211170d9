#pragma once
// Tracked ultrasound frames in memory: a stack of 8-bit images with their timestamps and
// named per-frame transforms, as in a PLUS sequence file (`Seq_FrameNNNN_ProbeToTrackerTransform`),
// plus static transforms (e.g. ImageToProbe from a PLUS configuration). Transforms are 4x4
// homogeneous matrices in mm (the PLUS convention); an image transform maps pixel indices
// (column, row, 0, 1) to mm.
//
// Readers/writers: PLUS sequence metafiles (.mha/.nrrd) and robus sessions (HDF5).
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "io/image_file.h"
#include "io/session.h"

namespace robus::volume {

struct TransformStream {
  std::vector<Eigen::Matrix4d> matrix;  // one per frame
  std::vector<std::uint8_t> valid;      // 1 = OK
};

struct TrackedFrames {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;      // N x height x width
  std::vector<double> t;                 // s
  std::vector<std::uint8_t> image_valid; // 1 = ImageStatus OK
  std::map<std::string, TransformStream> transforms;        // "ProbeToTracker" -> stream
  std::map<std::string, Eigen::Matrix4d> static_transforms; // "ImageToProbe" -> matrix
  std::string source;                    // file it came from (for messages)

  std::size_t size() const { return t.size(); }
  const std::uint8_t* frame(std::size_t i) const {
    return pixels.data() + i * static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  }
};

// Split "ProbeToTracker" into ("Probe", "Tracker"): at the first "To" followed by an upper-case
// letter. False when the name has no such split.
bool split_transform_name(const std::string& name, std::string* from, std::string* to);

// Checks a homogeneous rigid/affine transform: finite, bottom row 0 0 0 1, invertible.
// Returns "" when fine, else the problem.
std::string transform_problem(const Eigen::Matrix4d& m);

// PLUS sequence metafile (.mha/.nrrd; `.igs.mha`, `.seq.nrrd`). Throws InputError naming the
// file, the frame and the field on malformed input (missing timestamps, bad matrices, ...).
TrackedFrames read_plus_sequence(const std::string& path);
// The same on an image file already read (io::read_image_file or io::read_image_bytes); `path`
// names it in messages.
TrackedFrames plus_sequence_from_image(const io::ImageFile& image, const std::string& path);
void write_plus_sequence(const std::string& path, const TrackedFrames& frames, bool force);

// Tracked frames from a session whose probe_pose is sampled at the ultrasound times (the
// output of sync-frames): transform "ProbeTo<Frame>" (frame capitalised, e.g. ProbeToPhantom)
// in mm and the static ImageToProbe (pixel -> mm) from the ultrasound calibration.
// InputError when the session is not synchronised.
TrackedFrames tracked_frames_from_session(const io::Session& session, const std::string& path);

// The part of tracked frames that every conversion from a session shares (the reader above, and
// sync-frames, which interpolates the poses to the image times first), so that both name and
// scale the transforms alike. Fills `frames` with the ultrasound images (all marked valid), their
// times, `path` as the source and the static ImageToProbe (pixel -> mm) from the ultrasound
// calibration, unchecked; adds one per-frame stream named after `pose` ("<Body>To<Frame>",
// capitalised: probe in phantom -> "ProbeToPhantom") with an identity, not-valid entry per image.
// Returns that stream, for the caller to fill with the pose of each image in mm.
TransformStream& frames_from_session_images(const io::UltrasoundStream& us, const io::PoseStream& pose,
                                            const std::string& path, TrackedFrames* frames);

// Pixel (column, row) -> probe mm matrix from a session calibration, and back.
Eigen::Matrix4d image_to_probe_mm(const io::UltrasoundStream& us);
void set_session_calibration(const Eigen::Matrix4d& image_pixel_to_probe_mm, io::UltrasoundStream* us);

// Either reader by file type (HDF5 session or PLUS sequence).
TrackedFrames read_tracked_frames(const std::string& path);

// The same without a session's images (TrackedFrames::pixels left empty; FrameImages reads
// them from the file when needed): poses, times and calibration only. A PLUS sequence is read
// whole (its images come in one block of the file).
TrackedFrames read_tracked_poses(const std::string& path);

// The images of tracked frames, a batch at a time: pointers into TrackedFrames::pixels when the
// images are in memory, else read from the session file they came from (TrackedFrames::source)
// with consecutive frames in one read, so that a long session is never held whole.
class FrameImages {
 public:
  explicit FrameImages(const TrackedFrames& tracked);
  ~FrameImages();
  // Pixels (height x width) of the frames `indices` (into the tracked frames), valid until the
  // next load.
  const std::vector<const std::uint8_t*>& load(const std::vector<std::size_t>& indices);
  bool streamed() const { return reader_ != nullptr; }

 private:
  const TrackedFrames& tracked_;
  std::unique_ptr<io::SessionFrameReader> reader_;
  std::vector<std::uint8_t> storage_;
  std::vector<const std::uint8_t*> pixels_;
};

// The chain From -> To for frame i through the per-frame and static transforms (a small
// transform repository: breadth-first search, inverting edges as needed). nullopt when no
// path exists; *valid is false when a per-frame transform on the path is not OK.
std::optional<Eigen::Matrix4d> find_transform(const TrackedFrames& frames, const std::string& from,
                                              const std::string& to, std::size_t i, bool* valid);

// Names of every coordinate frame the file or configuration mentions.
std::vector<std::string> frame_names(const TrackedFrames& frames);

}  // namespace robus::volume
