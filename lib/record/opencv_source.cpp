#include "record/opencv_source.h"

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/errors.h"

namespace robus::record {

struct OpenCvImageSource::Impl {
  cv::VideoCapture cap;
};

OpenCvImageSource::OpenCvImageSource(const OpenCvSourceOptions& options) : o_(options), impl_(new Impl) {
  const bool numeric = !o_.device.empty() && o_.device.find_first_not_of("0123456789") == std::string::npos;
  struct stat st{};
  const bool exists = ::stat(o_.device.c_str(), &st) == 0;
  is_file_ = !numeric && exists && S_ISREG(st.st_mode);
  if (!numeric && !exists) {
    delete impl_;
    impl_ = nullptr;
    throw InputError(o_.device, "no such capture device or video file");
  }
  const bool ok = numeric ? impl_->cap.open(std::stoi(o_.device)) : impl_->cap.open(o_.device);
  if (!ok || !impl_->cap.isOpened()) {
    delete impl_;
    impl_ = nullptr;
    throw InputError(o_.device, "cannot open as an OpenCV capture device or video file");
  }
}

OpenCvImageSource::~OpenCvImageSource() { delete impl_; }

void OpenCvImageSource::run(const RecordingContext& ctx, StreamCounters& c) {
  double fps = o_.file_fps > 0 ? o_.file_fps : impl_->cap.get(cv::CAP_PROP_FPS);
  if (!(fps > 0 && fps < 1000)) fps = 30.0;
  auto next = std::chrono::steady_clock::now();
  cv::Mat frame, grey;
  std::uint64_t index = 0;
  while (!ctx.stop.load()) {
    if (is_file_) {
      std::this_thread::sleep_until(next);
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / fps));
    }
    if (!impl_->cap.read(frame) || frame.empty()) {
      if (is_file_) {
        ctx.event("images", "end", "end of video file " + o_.device + " after " + std::to_string(index) + " frames");
        return;
      }
      ++c.silences;
      ctx.event("images", "silence", "capture device " + o_.device + " gave no frame");
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      continue;
    }
    const double t = ctx.clock.now();
    if (frame.channels() == 3) cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    else if (frame.channels() == 4) cv::cvtColor(frame, grey, cv::COLOR_BGRA2GRAY);
    else grey = frame;
    if (grey.depth() != CV_8U) grey.convertTo(grey, CV_8U);
    RawImage img;
    img.t_host = t;
    img.t_device = is_file_ ? static_cast<double>(index) / fps : std::numeric_limits<double>::quiet_NaN();
    img.width = grey.cols;
    img.height = grey.rows;
    img.pixels.resize(static_cast<std::size_t>(grey.cols) * static_cast<std::size_t>(grey.rows));
    for (int r = 0; r < grey.rows; ++r) std::memcpy(img.pixels.data() + r * grey.cols, grey.ptr(r), grey.cols);
    ctx.journal.add(img);
    ++c.samples;
    ++index;
  }
}

}  // namespace robus::record
