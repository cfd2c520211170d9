// Stereo sequences from files, patterns and videos (see stereo_sequence.h).
#include "vision/stereo_sequence.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/errors.h"

namespace robus::vision {
namespace {

// Where the one integer conversion of a pattern is: [begin, end) and its width / zero padding.
struct Conversion {
  std::size_t begin = std::string::npos, end = 0;
  int width = 0;
  bool zero = false;
};

Conversion find_conversion(const std::string& s, int* count) {
  Conversion c;
  *count = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '%') continue;
    if (i + 1 < s.size() && s[i + 1] == '%') {
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    const bool zero = j < s.size() && s[j] == '0';
    while (j < s.size() && std::isdigit(static_cast<unsigned char>(s[j]))) ++j;
    if (j < s.size() && s[j] == 'd') {
      ++*count;
      c.begin = i;
      c.end = j + 1;
      c.zero = zero;
      c.width = j > i + 1 ? std::stoi(s.substr(i + 1, j - i - 1)) : 0;
      i = j;
    }
  }
  return c;
}

std::string unescape_percent(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    out += s[i];
    if (s[i] == '%' && i + 1 < s.size() && s[i + 1] == '%') ++i;
  }
  return out;
}

std::string size_text(const cv::Size& s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

// Every frame must have the first frame's size, and the first the calibration's.
void check_size(const std::string& what, const cv::Size& got, cv::Size& first, const cv::Size& calibration) {
  if (first.area() == 0) {
    if (got != calibration)
      throw InputError(what, "image is " + size_text(got) + ", the calibration's is " + size_text(calibration));
    first = got;
  } else if (got != first) {
    throw InputError(what, "image is " + size_text(got) + ", the sequence's first frame is " + size_text(first));
  }
}

cv::Mat load_image(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path, "cannot open (no such file)");
  cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  if (img.empty()) throw InputError(path, "not an image OpenCV can read");
  return img;
}

std::vector<std::string> expand(const std::vector<std::string>& items, int first, const char* side) {
  std::vector<std::string> out;
  for (const auto& item : items) {
    if (!is_index_pattern(item)) {
      out.push_back(item);
      continue;
    }
    std::error_code ec;
    std::size_t n = 0;
    for (int i = first;; ++i, ++n) {
      const std::string p = format_index(item, i);
      if (!std::filesystem::exists(p, ec)) break;
      out.push_back(p);
    }
    if (n == 0) throw InputError(format_index(item, first), std::string("no such file (the first of the ") + side + " pattern " + item + ")");
  }
  return out;
}

class FileSequence : public StereoSequence {
 public:
  FileSequence(std::vector<std::string> left, std::vector<std::string> right, cv::Size calibration)
      : left_(std::move(left)), right_(std::move(right)) {
    if (left_.size() != right_.size())
      throw UsageError(std::to_string(left_.size()) + " left and " + std::to_string(right_.size()) +
                       " right images: they must pair up");
    cv::Size first;
    for (std::size_t i = 0; i < left_.size(); ++i)
      for (const auto* path : {&left_[i], &right_[i]}) check_size(*path, load_image(*path).size(), first, calibration);
  }
  std::size_t size() const override { return left_.size(); }
  void read(std::size_t i, cv::Mat& l, cv::Mat& r) override {
    l = load_image(left_[i]);
    r = load_image(right_[i]);
  }
  std::string name(std::size_t i) const override { return left_[i] + " / " + right_[i]; }

 private:
  std::vector<std::string> left_, right_;
};

cv::VideoCapture open_video(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path, "cannot open (no such file)");
  cv::VideoCapture cap(path);
  if (!cap.isOpened()) throw InputError(path, "not a video OpenCV can read");
  return cap;
}

// Decodes a whole video to count its frames and check their sizes (the halves' for side by side).
std::size_t scan_video(const std::string& path, bool halves, cv::Size& first, const cv::Size& calibration) {
  cv::VideoCapture cap = open_video(path);
  cv::Mat f;
  std::size_t n = 0;
  while (cap.read(f)) {
    if (halves && f.cols % 2 != 0)
      throw InputError(path, "frame " + std::to_string(n) + " is " + std::to_string(f.cols) +
                                 " pixels wide: a side-by-side frame has two halves of one width");
    const cv::Size s(halves ? f.cols / 2 : f.cols, f.rows);
    check_size(path + " frame " + std::to_string(n), s, first, calibration);
    ++n;
  }
  if (n == 0) throw InputError(path, "no frame could be decoded");
  return n;
}

class VideoSequence : public StereoSequence {
 public:
  VideoSequence(std::string left, std::string right, cv::Size calibration)
      : left_path_(std::move(left)), right_path_(std::move(right)) {
    cv::Size first;
    const bool sbs = right_path_.empty();
    n_ = scan_video(left_path_, sbs, first, calibration);
    if (!sbs) {
      const std::size_t nr = scan_video(right_path_, false, first, calibration);
      if (nr != n_)
        throw InputError(right_path_, std::to_string(nr) + " frames, the left video " + left_path_ + " has " +
                                          std::to_string(n_) + ": they must pair up");
      right_ = open_video(right_path_);
    }
    left_ = open_video(left_path_);
  }
  std::size_t size() const override { return n_; }
  void read(std::size_t i, cv::Mat& l, cv::Mat& r) override {
    if (i != next_) throw std::logic_error("VideoSequence::read: frames are read in order");
    ++next_;
    cv::Mat f;
    if (!left_.read(f)) throw RuntimeFailure(left_path_ + ": frame " + std::to_string(i) + " could not be decoded again");
    if (right_path_.empty()) {
      const int w = f.cols / 2;
      l = f(cv::Rect(0, 0, w, f.rows)).clone();
      r = f(cv::Rect(w, 0, w, f.rows)).clone();
      return;
    }
    l = f;
    if (!right_.read(r)) throw RuntimeFailure(right_path_ + ": frame " + std::to_string(i) + " could not be decoded again");
  }
  std::string name(std::size_t i) const override {
    return (right_path_.empty() ? left_path_ : left_path_ + " / " + right_path_) + " frame " + std::to_string(i);
  }

 private:
  std::string left_path_, right_path_;
  cv::VideoCapture left_, right_;
  std::size_t n_ = 0, next_ = 0;
};

}  // namespace

bool is_index_pattern(const std::string& s) {
  int count = 0;
  find_conversion(s, &count);
  return count == 1;
}

std::string format_index(const std::string& pattern, int index) {
  int count = 0;
  const Conversion c = find_conversion(pattern, &count);
  if (count != 1) throw UsageError(pattern + ": not a pattern with one integer conversion (e.g. cloud_%03d.pcd)");
  std::string num = std::to_string(std::abs(index));
  const std::size_t width = static_cast<std::size_t>(std::max(0, c.width - (index < 0 ? 1 : 0)));
  if (num.size() < width) num.insert(0, width - num.size(), c.zero ? '0' : ' ');
  if (index < 0) num.insert(0, 1, '-');
  return unescape_percent(pattern.substr(0, c.begin)) + num + unescape_percent(pattern.substr(c.end));
}

bool is_video_path(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  for (const char* v : {".avi", ".mp4", ".mkv", ".mov", ".webm", ".mpg", ".mpeg", ".m4v"})
    if (ext == v) return true;
  return false;
}

std::unique_ptr<StereoSequence> open_stereo_sequence(const StereoSequenceSpec& spec, cv::Size calibration) {
  if (!spec.side_by_side.empty()) {
    if (!spec.left.empty() || !spec.right.empty()) throw UsageError("--side-by-side replaces --left and --right");
    return std::make_unique<VideoSequence>(spec.side_by_side, "", calibration);
  }
  if (spec.left.empty() || spec.right.empty()) throw UsageError("give left and right images (or --side-by-side VIDEO)");
  const bool lv = spec.left.size() == 1 && is_video_path(spec.left[0]);
  const bool rv = spec.right.size() == 1 && is_video_path(spec.right[0]);
  if (lv != rv) throw UsageError("a left video needs a right video (and images need images)");
  if (lv) return std::make_unique<VideoSequence>(spec.left[0], spec.right[0], calibration);
  std::vector<std::string> left = expand(spec.left, spec.first, "left");  // the left side's problems first
  std::vector<std::string> right = expand(spec.right, spec.first, "right");
  return std::make_unique<FileSequence>(std::move(left), std::move(right), calibration);
}

}  // namespace robus::vision
