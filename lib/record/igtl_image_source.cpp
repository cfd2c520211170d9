#include "record/igtl_image_source.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <regex>

#include "core/errors.h"
#include "core/log.h"
#include "record/igtl_client.h"
#include "record/igtl_reader.h"

namespace robus::record {
namespace {

constexpr unsigned kFresh = 4u;  // triple buffer: the handed-over slot has not been taken yet
constexpr unsigned kSlotMask = 3u;

std::string where(const IgtlImageOptions& o) { return o.host + ":" + std::to_string(o.port); }

}  // namespace

std::pair<int, int> parse_image_size(const std::string& text, const std::string& option) {
  static const std::regex re(R"(^(\d{1,5})x(\d{1,5})$)");
  std::smatch m;
  if (!std::regex_match(text, m, re)) throw UsageError(option + " " + text + ": expected WIDTHxHEIGHT, e.g. 640x480");
  const int w = std::stoi(m[1]), h = std::stoi(m[2]);
  if (w <= 0 || h <= 0 || w > 8192 || h > 8192)
    throw UsageError(option + " " + text + ": width and height must be within 1..8192 pixels");
  return {w, h};
}

IgtlImageOptions parse_igtl_image_url(const std::string& url, const std::string& option) {
  const IgtlOptions c = parse_igtl_url(url, option);
  IgtlImageOptions o;
  o.host = c.host;
  o.port = c.port;
  return o;
}

nlohmann::json IgtlImageCounters::to_json() const {
  return {{"frames", frames.load()},         {"skipped", skipped.load()},     {"unexpected", unexpected.load()},
          {"garbage", garbage.load()},       {"reconnects", reconnects.load()}};
}

IgtlImageSource::IgtlImageSource(const IgtlImageOptions& options) : o_(options), shared_(2u) {
  if (!o_.now) throw UsageError("IGTL image source: no controller clock given");
  if (o_.width <= 0 || o_.height <= 0) throw UsageError("IGTL image source: the image size must be positive");
  if (!(o_.rate_hz > 0.0) || !std::isfinite(o_.rate_hz))
    throw UsageError("IGTL image source: the image rate must be a positive number of frames per second");
  if (!o_.image_to_probe.allFinite()) throw UsageError("IGTL image source: image_to_probe is not finite");
  // All pixel storage up front: the receive thread copies into it, the cycle only reads it.
  for (Slot& s : slots_) s.pixels.assign(static_cast<std::size_t>(o_.width) * static_cast<std::size_t>(o_.height), 0);
  thread_ = std::thread([this] { run(); });
}

IgtlImageSource::~IgtlImageSource() { stop(); }

void IgtlImageSource::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

arm::UltrasoundStreamInfo IgtlImageSource::stream_info() const {
  arm::UltrasoundStreamInfo s;
  s.present = true;
  s.rate_hz = o_.rate_hz;
  s.width = o_.width;
  s.height = o_.height;
  return s;
}

bool IgtlImageSource::latest(arm::UltrasoundFrame& frame) const {
  if (shared_.load(std::memory_order_acquire) & kFresh)
    front_ = static_cast<int>(shared_.exchange(static_cast<unsigned>(front_), std::memory_order_acq_rel) & kSlotMask);
  const Slot& s = slots_[static_cast<std::size_t>(front_)];
  if (s.index == 0) return false;
  frame.t = s.t;
  frame.index = s.index;
  frame.width = o_.width;
  frame.height = o_.height;
  frame.pixels = s.pixels.data();
  frame.spacing_x_m = s.spacing_x_m;
  frame.spacing_y_m = s.spacing_y_m;
  frame.image_to_probe = o_.image_to_probe;
  return true;
}

void IgtlImageSource::publish() {
  back_ = static_cast<int>(shared_.exchange(static_cast<unsigned>(back_) | kFresh, std::memory_order_acq_rel) &
                           kSlotMask);
}

void IgtlImageSource::run() {
  bool ever = false, reported_down = false, reported_bad_size = false;
  while (!stop_.load()) {
    const int fd = igtl_connect(o_.host, o_.port);
    if (fd < 0) {
      if (!reported_down) log::warn("images: cannot connect to ", where(o_), "; retrying");
      reported_down = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      continue;
    }
    if (ever) {
      ++counters_.reconnects;
      log::warn("images: connected again to ", where(o_));
    }
    ever = true;
    reported_down = false;
    connected_ = true;
    session(fd, reported_bad_size);
    connected_ = false;
    ::close(fd);
    if (!stop_.load()) {
      log::warn("images: connection to ", where(o_), " lost; reconnecting");
      reported_down = true;
    }
  }
}

void IgtlImageSource::session(int fd, bool& reported_bad_size) {
  IgtlStreamReader reader(fd, stop_, o_.now);
  const IgtlStreamReader::Want want = [this](const std::string& type, const std::string& name) {
    return type == "IMAGE" && (o_.image_name.empty() || name == o_.image_name);
  };
  const std::size_t frame_bytes = static_cast<std::size_t>(o_.width) * static_cast<std::size_t>(o_.height);
  while (!stop_.load()) {
    const IgtlRead r = reader.next(want);
    if (r == IgtlRead::kClosed || r == IgtlRead::kStopped) return;
    if (r == IgtlRead::kBadHeader) {
      // The stream is out of step: only a new connection resynchronises it.
      ++counters_.garbage;
      log::warn("images: invalid OpenIGTLink header from ", where(o_), "; reconnecting");
      return;
    }
    if (r == IgtlRead::kBadBody) {
      ++counters_.garbage;
      continue;
    }
    if (r == IgtlRead::kSkipped) {
      ++counters_.unexpected;
      continue;
    }
    igtl::ImageMessage* im = reader.image();
    int dims[3];
    im->GetDimensions(dims);
    float sp[3];
    im->GetSpacing(sp);
    // A sub-volume update carries only part of the pixels, not a frame of its own; a body too short
    // for the dimensions it announces is not one either.
    const std::uint8_t* pixels = igtl_grey_frame_pixels(*im);
    const bool grey_2d = pixels != nullptr;
    const bool spacing_ok = std::isfinite(sp[0]) && std::isfinite(sp[1]) && sp[0] > 0.0f && sp[1] > 0.0f;
    if (!grey_2d || !spacing_ok || dims[0] != o_.width || dims[1] != o_.height) {
      // The recording was sized from the announced stream; another size cannot be recorded.
      ++counters_.skipped;
      if (!reported_bad_size)
        log::warn("images: skipping IMAGE '", reader.name(), "' of ", dims[0], "x", dims[1], "x", dims[2],
                  grey_2d ? "" : " (not 8-bit grey 2-D)", spacing_ok ? "" : " (invalid spacing)", ": expected ",
                  o_.width, "x", o_.height, " 8-bit grey (--image-size)");
      reported_bad_size = true;
      continue;
    }
    Slot& s = slots_[static_cast<std::size_t>(back_)];
    std::memcpy(s.pixels.data(), pixels, frame_bytes);
    s.t = reader.arrival_t();
    s.index = next_index_++;
    s.spacing_x_m = sp[0] * 1e-3;  // OpenIGTLink spacing is in mm
    s.spacing_y_m = sp[1] * 1e-3;
    publish();
    ++counters_.frames;
  }
}

}  // namespace robus::record
