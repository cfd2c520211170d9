// Harness igtl: OpenIGTLink streams as the recording client and the live image source read them:
// IgtlStreamReader over a connected socket (the input is the byte stream a peer sent, then the
// peer hangs up), every TRANSFORM, TDATA and IMAGE wanted, and every image through
// igtl_grey_frame_pixels, whose pixels are then read in full (as the recorders copy them).
//
// The CRC-64 of each body is set right before the bytes are sent (where the input holds a header
// and its body), so that the fuzzer reaches the body decoders instead of stopping at the CRC.
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <numeric>
#include <vector>

#include <openigtlink/igtl_util.h>

#include "fuzz_support.h"
#include "record/igtl_reader.h"

namespace {

constexpr std::size_t kHeaderSize = 58;

std::uint64_t get_be64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return v;
}

void put_be64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 7; i >= 0; --i, v >>= 8) p[i] = static_cast<std::uint8_t>(v);
}

// The input with each message's CRC field (header bytes 50..57) set to the CRC-64 of its body.
std::vector<std::uint8_t> with_body_crcs(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> s(data, data + size);
  for (std::size_t at = 0; at + kHeaderSize <= s.size();) {
    const std::uint64_t body = get_be64(s.data() + at + 42);
    if (body > s.size() - at - kHeaderSize) break;
    put_be64(s.data() + at + 50, crc64(s.data() + at + kHeaderSize, body, 0ULL));
    at += kHeaderSize + static_cast<std::size_t>(body);
  }
  return s;
}

}  // namespace

ROBUS_FUZZ_HARNESS(igtl) {
  robus::fuzz::Outcome outcome;
  outcome.path = "stream";
  if (size > 100000) return outcome;  // more than a socket buffer holds without a reader
  const std::vector<std::uint8_t> stream = with_body_crcs(data, size);
  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM, 0, fds) != 0) std::abort();
  int sndbuf = 1 << 20;
  ::setsockopt(fds[1], SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
  if (!stream.empty() && ::send(fds[1], stream.data(), stream.size(), MSG_DONTWAIT) != static_cast<ssize_t>(stream.size())) {
    ::close(fds[0]);
    ::close(fds[1]);
    return outcome;
  }
  ::close(fds[1]);  // the peer hangs up after its bytes
  const std::atomic<bool> stop{false};
  robus::record::IgtlStreamReader reader(fds[0], stop, [] { return 0.0; });
  const auto want = [](const std::string&, const std::string&) { return true; };
  unsigned pixel_sum = 0;
  for (int messages = 0; messages < 1000; ++messages) {
    const auto r = reader.next(want);
    if (r == robus::record::IgtlRead::kClosed || r == robus::record::IgtlRead::kStopped ||
        r == robus::record::IgtlRead::kBadHeader)
      break;
    if (r != robus::record::IgtlRead::kMessage) continue;
    outcome.read = true;
    (void)robus::record::igtl_device_time(reader.message());
    if (igtl::ImageMessage* im = reader.image()) {
      if (const std::uint8_t* px = robus::record::igtl_grey_frame_pixels(*im)) {
        int dims[3];
        im->GetDimensions(dims);
        pixel_sum = std::accumulate(px, px + static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]), pixel_sum);
      }
    } else if (igtl::TrackingDataMessage* td = reader.tracking_data()) {
      for (int i = 0; i < td->GetNumberOfTrackingDataElements(); ++i) {
        igtl::TrackingDataElement::Pointer e;
        td->GetTrackingDataElement(i, e);
        igtl::Matrix4x4 m;
        e->GetMatrix(m);
      }
    } else if (igtl::TransformMessage* tm = reader.transform()) {
      igtl::Matrix4x4 m;
      tm->GetMatrix(m);
    }
  }
  ::close(fds[0]);
  if (!outcome.read) outcome.refusal = "stream: no whole message with a valid body";
  (void)pixel_sum;
  return outcome;
}
