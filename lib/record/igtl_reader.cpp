#include "record/igtl_reader.h"

#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include <openigtlink/igtl_image.h>
#include <openigtlink/igtl_tdata.h>
#include <openigtlink/igtl_transform.h>

namespace robus::record {
namespace {

constexpr std::uint64_t kMaxBody = 64ull << 20;  // no tracker or 2D frame message is bigger
constexpr std::size_t kSkipChunk = 64 << 10;

enum class Io { kOk, kClosed, kStopped };

// Reads exactly n bytes, polling so a stop request is seen within 100 ms.
Io read_exact(int fd, void* data, std::size_t n, const std::atomic<bool>& stop) {
  auto* p = static_cast<std::uint8_t*>(data);
  std::size_t got = 0;
  while (got < n) {
    if (stop.load()) return Io::kStopped;
    pollfd pfd{fd, POLLIN, 0};
    const int r = ::poll(&pfd, 1, 100);
    if (r < 0 && errno != EINTR) return Io::kClosed;
    if (r <= 0) continue;
    const ssize_t k = ::recv(fd, p + got, n - got, 0);
    if (k == 0) return Io::kClosed;
    if (k < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return Io::kClosed;
    }
    got += static_cast<std::size_t>(k);
  }
  return Io::kOk;
}

IgtlRead as_read(Io io) { return io == Io::kStopped ? IgtlRead::kStopped : IgtlRead::kClosed; }

// Whether libopenigtlink 1.11 can unpack this body of `type` without leaving it: the library
// trusts the header's body size, so a TRANSFORM shorter than its 48 bytes or an IMAGE shorter
// than its 72-byte image header is byte-swapped in place past the end of the buffer (a heap
// overflow the igtl fuzzer found), and a TDATA element name without a NUL within its 20 bytes is
// read with strlen past the element (past the body for the last one).
bool body_fits_library(const std::string& type, const std::uint8_t* body, std::uint64_t bytes) {
  if (type == "TRANSFORM") return bytes >= IGTL_TRANSFORM_SIZE;
  if (type == "IMAGE") return bytes >= IGTL_IMAGE_HEADER_SIZE;
  // TDATA: elements of 70 bytes, each starting with its name.
  for (std::uint64_t at = 0; at + IGTL_TDATA_ELEMENT_SIZE <= bytes; at += IGTL_TDATA_ELEMENT_SIZE)
    if (!std::memchr(body + at, 0, IGTL_TDATA_LEN_NAME)) return false;
  return true;
}

}  // namespace

int igtl_connect(const std::string& host, int port) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res) != 0 || !res) return -1;
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0 || ::connect(fd, res->ai_addr, res->ai_addrlen) != 0) {
    if (fd >= 0) ::close(fd);
    freeaddrinfo(res);
    return -1;
  }
  freeaddrinfo(res);
  int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return fd;
}

double igtl_device_time(igtl::MessageBase* m) {
  unsigned int sec = 0, frac = 0;
  m->GetTimeStamp(&sec, &frac);
  if (sec == 0 && frac == 0) return std::nan("");
  return static_cast<double>(sec) + static_cast<double>(frac) / 4294967296.0;
}

const std::uint8_t* igtl_grey_frame_pixels(igtl::ImageMessage& im) {
  int dims[3], sub[3], off[3];
  im.GetDimensions(dims);
  im.GetSubVolume(sub, off);
  if (im.GetScalarType() != igtl::ImageMessage::TYPE_UINT8 || im.GetNumComponents() != 1 || dims[2] != 1 ||
      dims[0] <= 0 || dims[1] <= 0 || sub[0] != dims[0] || sub[1] != dims[1] || sub[2] != dims[2] ||
      off[0] != 0 || off[1] != 0 || off[2] != 0)
    return nullptr;
  const auto* body = static_cast<const std::uint8_t*>(im.GetPackBodyPointer());
  const auto* pixels = static_cast<const std::uint8_t*>(im.GetScalarPointer());
  const auto body_size = static_cast<std::uint64_t>(std::max(0, im.GetPackBodySize()));
  if (!body || !pixels || pixels < body) return nullptr;
  const auto start = static_cast<std::uint64_t>(pixels - body);
  const std::uint64_t bytes = static_cast<std::uint64_t>(dims[0]) * static_cast<std::uint64_t>(dims[1]);
  if (start > body_size || bytes > body_size - start) return nullptr;
  return pixels;
}

IgtlStreamReader::IgtlStreamReader(int fd, const std::atomic<bool>& stop, std::function<double()> clock)
    : fd_(fd), stop_(stop), clock_(std::move(clock)), header_(igtl::MessageHeader::New()) {}

bool IgtlStreamReader::skip_body() {
  scratch_.resize(static_cast<std::size_t>(std::min<std::uint64_t>(body_, kSkipChunk)));
  for (std::uint64_t left = body_; left > 0;) {
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, scratch_.size()));
    if (read_exact(fd_, scratch_.data(), n, stop_) != Io::kOk) return false;
    left -= n;
  }
  return true;
}

void IgtlStreamReader::drop_message() {
  message_ = nullptr;
  transform_ = nullptr;
  tdata_ = nullptr;
  image_ = nullptr;
}

IgtlRead IgtlStreamReader::next(const Want& want) {
  drop_message();
  header_->InitPack();
  const Io io = read_exact(fd_, header_->GetPackPointer(), static_cast<std::size_t>(header_->GetPackSize()), stop_);
  if (io != Io::kOk) return as_read(io);
  arrival_t_ = clock_ ? clock_() : 0.0;
  // Version and body size straight from the wire (big-endian), before trusting anything.
  const auto* raw = static_cast<const std::uint8_t*>(header_->GetPackPointer());
  version_ = static_cast<std::uint16_t>((raw[0] << 8) | raw[1]);
  body_ = 0;
  for (int i = 0; i < 8; ++i) body_ = (body_ << 8) | raw[42 + i];
  header_->Unpack();
  type_ = header_->GetDeviceType();
  name_ = header_->GetDeviceName();
  if ((version_ != 1 && version_ != 2) || body_ > kMaxBody) return IgtlRead::kBadHeader;
  const bool known = type_ == "TRANSFORM" || type_ == "TDATA" || type_ == "IMAGE";
  if (!known || !want(type_, name_)) return skip_body() ? IgtlRead::kSkipped : IgtlRead::kClosed;
  if (type_ == "TRANSFORM") message_ = transform_ = igtl::TransformMessage::New();
  else if (type_ == "TDATA") message_ = tdata_ = igtl::TrackingDataMessage::New();
  else message_ = image_ = igtl::ImageMessage::New();
  message_->SetMessageHeader(header_);
  message_->AllocatePack();
  if (static_cast<std::uint64_t>(message_->GetPackBodySize()) != body_) {
    // A body the library would not lay out like this: read past it, the stream stays in step.
    drop_message();
    return skip_body() ? IgtlRead::kBadBody : IgtlRead::kClosed;
  }
  const Io body_io = read_exact(fd_, message_->GetPackBodyPointer(), static_cast<std::size_t>(body_), stop_);
  if (body_io != Io::kOk) return as_read(body_io);
  if (!body_fits_library(type_, static_cast<const std::uint8_t*>(message_->GetPackBodyPointer()), body_)) {
    drop_message();
    return IgtlRead::kBadBody;
  }
  // Unpack(1) checks the CRC-64 of the body against the header's.
  if (!(message_->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) {
    drop_message();
    return IgtlRead::kBadBody;
  }
  return IgtlRead::kMessage;
}

}  // namespace robus::record
