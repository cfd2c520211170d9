#include "record/igtl_client.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <regex>
#include <thread>
#include <vector>

#include <openigtlink/igtlImageMessage.h>
#include <openigtlink/igtlMessageHeader.h>
#include <openigtlink/igtlTrackingDataMessage.h>
#include <openigtlink/igtlTransformMessage.h>

#include <Eigen/Geometry>

#include "core/errors.h"

namespace robus::record {
namespace {

constexpr std::uint64_t kMaxBody = 64ull << 20;  // no tracker or 2D frame message is bigger

enum class Read { kOk, kClosed, kStopped };

// Reads exactly n bytes, polling so a stop request is seen within 100 ms.
Read read_exact(int fd, void* data, std::size_t n, const std::atomic<bool>& stop) {
  auto* p = static_cast<std::uint8_t*>(data);
  std::size_t got = 0;
  while (got < n) {
    if (stop.load()) return Read::kStopped;
    pollfd pfd{fd, POLLIN, 0};
    const int r = ::poll(&pfd, 1, 100);
    if (r < 0 && errno != EINTR) return Read::kClosed;
    if (r <= 0) continue;
    const ssize_t k = ::recv(fd, p + got, n - got, 0);
    if (k == 0) return Read::kClosed;
    if (k < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return Read::kClosed;
    }
    got += static_cast<std::size_t>(k);
  }
  return Read::kOk;
}

int connect_to(const std::string& host, int port) {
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

double device_time(igtl::MessageBase* m) {
  unsigned int sec = 0, frac = 0;
  m->GetTimeStamp(&sec, &frac);
  if (sec == 0 && frac == 0) return std::nan("");
  return static_cast<double>(sec) + static_cast<double>(frac) / 4294967296.0;
}

RawPose pose_from_matrix(const igtl::Matrix4x4& m, double t_host, double t_device) {
  RawPose p;
  p.t_host = t_host;
  p.t_device = t_device;
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = m[r][c];
  const bool finite = R.allFinite() && std::isfinite(m[0][3]) && std::isfinite(m[1][3]) && std::isfinite(m[2][3]);
  // PLUS marks a missing pose with an invalid (e.g. all-zero) matrix.
  p.valid = finite && (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-3 && R.determinant() > 0;
  if (p.valid) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(R).normalized();
    p.orientation = {q.w(), q.x(), q.y(), q.z()};
    p.position = {m[0][3], m[1][3], m[2][3]};
  }
  return p;
}

}  // namespace

IgtlOptions parse_igtl_url(const std::string& url) {
  static const std::regex re(R"(^igtl://([^:/]+)(?::(\d+))?/?$)");
  std::smatch m;
  if (!std::regex_match(url, m, re)) throw UsageError("--tracker " + url + ": expected igtl://HOST[:PORT]");
  IgtlOptions o;
  o.host = m[1];
  if (m[2].matched) o.port = std::stoi(m[2]);
  if (o.port <= 0 || o.port > 65535) throw UsageError("--tracker " + url + ": port out of range");
  return o;
}

void IgtlClient::run(const RecordingContext& ctx, StreamCounters& pc, StreamCounters& ic) {
  bool ever = false, reported_down = false;
  while (!ctx.stop.load()) {
    const int fd = connect_to(o_.host, o_.port);
    if (fd < 0) {
      if (!reported_down) {
        ctx.event("igtl", "disconnected", "cannot connect to " + o_.host + ":" + std::to_string(o_.port) +
                                              "; retrying");
        reported_down = true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      continue;
    }
    if (ever) {
      ++pc.reconnects;
      ctx.event("igtl", "reconnected", "connected again to " + o_.host + ":" + std::to_string(o_.port));
    }
    ever = true;
    reported_down = false;
    session(fd, ctx, pc, ic);
    ::close(fd);
    if (!ctx.stop.load()) {
      ++pc.silences;
      ctx.event("igtl", "disconnected", "connection to " + o_.host + ":" + std::to_string(o_.port) + " lost");
      reported_down = true;
    }
  }
}

void IgtlClient::session(int fd, const RecordingContext& ctx, StreamCounters& pc, StreamCounters& ic) {
  igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
  while (!ctx.stop.load()) {
    header->InitPack();
    if (read_exact(fd, header->GetPackPointer(), static_cast<std::size_t>(header->GetPackSize()), ctx.stop) != Read::kOk)
      return;
    const double t = ctx.clock.now();
    // Version and body size straight from the wire (big-endian), before trusting anything.
    const auto* raw = static_cast<const std::uint8_t*>(header->GetPackPointer());
    const std::uint16_t version = static_cast<std::uint16_t>((raw[0] << 8) | raw[1]);
    std::uint64_t body = 0;
    for (int i = 0; i < 8; ++i) body = (body << 8) | raw[42 + i];
    header->Unpack();
    const std::string type = header->GetDeviceType();
    const std::string name = header->GetDeviceName();
    if ((version != 1 && version != 2) || body > kMaxBody) {
      // Nothing after a broken header can be trusted: resynchronise by reconnecting.
      ++pc.garbage;
      ctx.event("igtl", "garbage", "invalid OpenIGTLink header (version " + std::to_string(version) + ", body " +
                                       std::to_string(body) + " bytes); reconnecting");
      return;
    }
    const bool is_pose = o_.record_pose && (type == "TRANSFORM" || type == "TDATA");
    const bool is_image = o_.record_images && type == "IMAGE" && (o_.image_name.empty() || name == o_.image_name);
    if (!is_pose && !is_image) {
      std::vector<std::uint8_t> skip(static_cast<std::size_t>(body));
      if (read_exact(fd, skip.data(), skip.size(), ctx.stop) != Read::kOk) return;
      ++(type == "IMAGE" ? ic : pc).unexpected;
      continue;
    }
    igtl::MessageBase::Pointer msg;
    igtl::TransformMessage::Pointer tm;
    igtl::TrackingDataMessage::Pointer td;
    igtl::ImageMessage::Pointer im;
    if (type == "TRANSFORM") msg = tm = igtl::TransformMessage::New();
    else if (type == "TDATA") msg = td = igtl::TrackingDataMessage::New();
    else msg = im = igtl::ImageMessage::New();
    msg->SetMessageHeader(header);
    msg->AllocatePack();
    if (static_cast<std::uint64_t>(msg->GetPackBodySize()) != body) return;
    if (read_exact(fd, msg->GetPackBodyPointer(), body, ctx.stop) != Read::kOk) return;
    const int unpacked = msg->Unpack(1);
    StreamCounters& c = is_image ? ic : pc;
    if (!(unpacked & igtl::MessageHeader::UNPACK_BODY)) {
      ++c.garbage;  // CRC mismatch or a body that does not parse: skip this message only
      continue;
    }
    const double td_time = device_time(msg);
    if (tm) {
      if (name != o_.probe_name) {
        ++c.unexpected;
        continue;
      }
      igtl::Matrix4x4 m;
      tm->GetMatrix(m);
      ctx.journal.add(pose_from_matrix(m, t, td_time));
      ++c.samples;
    } else if (td) {
      bool found = false;
      for (int i = 0; i < td->GetNumberOfTrackingDataElements(); ++i) {
        igtl::TrackingDataElement::Pointer e;
        td->GetTrackingDataElement(i, e);
        if (std::string(e->GetName()) != o_.probe_name) continue;
        igtl::Matrix4x4 m;
        e->GetMatrix(m);
        ctx.journal.add(pose_from_matrix(m, t, td_time));
        ++c.samples;
        found = true;
      }
      if (!found) ++c.unexpected;
    } else {
      int dims[3];
      im->GetDimensions(dims);
      if (im->GetScalarType() != igtl::ImageMessage::TYPE_UINT8 || im->GetNumComponents() != 1 || dims[2] != 1 ||
          dims[0] <= 0 || dims[1] <= 0) {
        ++c.unexpected;  // only 8-bit grey 2-D B-mode frames are recorded
        continue;
      }
      RawImage img;
      img.t_host = t;
      img.t_device = td_time;
      img.width = dims[0];
      img.height = dims[1];
      float sp[3];
      im->GetSpacing(sp);
      img.spacing_x_m = sp[0] * 1e-3;  // OpenIGTLink image spacing is in mm
      img.spacing_y_m = sp[1] * 1e-3;
      const auto* px = static_cast<const std::uint8_t*>(im->GetScalarPointer());
      img.pixels.assign(px, px + static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]));
      ctx.journal.add(img);
      ++c.samples;
    }
  }
}

}  // namespace robus::record
