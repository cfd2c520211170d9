#pragma once
// The pairs of a stereo sequence, from
//   - image files: a left and a right list, pair i = (left[i], right[i]); an item may be a printf
//     pattern with one integer conversion (%d, %03d, ...), expanded from index `first` up to the
//     first missing file,
//   - two videos (left and right, frame i with frame i), or one side-by-side video (the left
//     camera in the left half of each frame), read through cv::VideoCapture (any container and
//     codec OpenCV's video I/O reads, e.g. an MJPG AVI).
// open_stereo_sequence checks the whole sequence before anything is computed: every file exists and
// decodes, the two sides have as many frames, every frame has the first frame's size and that is
// the calibration's. InputError naming the file (and the frame of a video) otherwise. The frames are
// decoded again when read, so a long sequence is not held in memory.
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace robus::vision {

struct StereoSequenceSpec {
  std::vector<std::string> left, right;  // files, patterns, or one video per side
  std::string side_by_side;              // one video, left|right halves (then left and right are empty)
  int first = 0;                         // first index of a pattern
};

// Whether `s` holds one printf integer conversion (%d, %5d, %05d); "%%" is a literal percent.
bool is_index_pattern(const std::string& s);
// The pattern with `index` put in (UsageError when it is not one pattern).
std::string format_index(const std::string& pattern, int index);
// A video by its file name's extension (avi, mp4, mkv, mov, webm, mpg, mpeg, m4v).
bool is_video_path(const std::string& path);

class StereoSequence {
 public:
  virtual ~StereoSequence() = default;
  virtual std::size_t size() const = 0;
  // The pairs in order (videos are read forward only: call with i = 0, 1, ...); BGR 8-bit.
  virtual void read(std::size_t i, cv::Mat& left, cv::Mat& right) = 0;
  // "left.png / right.png" or "video.avi frame 3" (for logs and provenance).
  virtual std::string name(std::size_t i) const = 0;
};

std::unique_ptr<StereoSequence> open_stereo_sequence(const StereoSequenceSpec& spec, cv::Size calibration_size);

}  // namespace robus::vision
