#include "record/peers.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstring>

#include <openigtlink/igtlImageMessage.h>
#include <openigtlink/igtlStatusMessage.h>
#include <openigtlink/igtlTrackingDataMessage.h>
#include <openigtlink/igtlTransformMessage.h>

#include "core/errors.h"
#include "record/clock.h"
#include "record/netft_rdt.h"
#include "record/socket_io.h"

namespace robus::record {
namespace {

using steady = std::chrono::steady_clock;

int bind_loopback(int type, int port, int* bound_port) {
  const int fd = ::socket(AF_INET, type | SOCK_CLOEXEC, 0);
  if (fd < 0) throw RuntimeFailure("peer: cannot create a socket");
  int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    throw RuntimeFailure("peer: cannot bind 127.0.0.1:" + std::to_string(port) + ": " + std::strerror(errno));
  }
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  *bound_port = ntohs(a.sin_port);
  return fd;
}

void stamp(igtl::MessageBase* m) {
  const double now = realtime_now();
  const double sec = std::floor(now);
  m->SetTimeStamp(static_cast<unsigned int>(sec), static_cast<unsigned int>((now - sec) * 4294967296.0));
}

}  // namespace

// --- RDT ------------------------------------------------------------------------------------

RdtSensorPeer::RdtSensorPeer(const RdtPeerOptions& options, WrenchFunction wrench)
    : o_(options), wrench_(std::move(wrench)) {
  fd_ = bind_loopback(SOCK_DGRAM, o_.port, &port_);
  thread_ = std::thread([this] { run(); });
}

RdtSensorPeer::~RdtSensorPeer() { stop(); }

void RdtSensorPeer::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::vector<std::pair<std::uint32_t, double>> RdtSensorPeer::send_log() const {
  std::lock_guard<std::mutex> lock(log_mutex_);
  return log_;
}

void RdtSensorPeer::run() {
  bool streaming = false, have_client = false;
  sockaddr_in client{};
  steady::time_point t0 = o_.epoch, next{};
  const bool fixed_epoch = o_.epoch != steady::time_point{};
  bool started_once = false;
  std::uint32_t rdt_seq = 0, ft_seq = 0;
  std::array<double, 6> bias{};
  const auto period = std::chrono::duration_cast<steady::duration>(std::chrono::duration<double>(1.0 / o_.rate_hz));
  std::uint64_t emitted = 0;
  while (!stop_.load()) {
    // Requests: poll without blocking while streaming, else wait up to 20 ms.
    pollfd pfd{fd_, POLLIN, 0};
    int timeout_ms = 20;
    if (streaming) {
      const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(next - steady::now()).count();
      timeout_ms = static_cast<int>(std::max<long long>(0, wait));
    }
    if (::poll(&pfd, 1, timeout_ms) > 0) {
      std::uint8_t buf[64];
      sockaddr_in from{};
      socklen_t len = sizeof from;
      const ssize_t n = ::recvfrom(fd_, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &len);
      const auto req = n > 0 ? parse_rdt_request(buf, static_cast<std::size_t>(n)) : std::nullopt;
      if (req) {
        const double t = std::chrono::duration<double>(steady::now() - t0).count();
        const bool paused = started_once && o_.pause_at_s >= 0 && t >= o_.pause_at_s && t < o_.pause_at_s + o_.pause_for_s;
        if (req->first == kRdtStartRealtime && !paused) {
          client = from;
          have_client = true;
          if (!started_once && !fixed_epoch) t0 = steady::now();
          started_once = true;
          streaming = true;
          rdt_seq = 0;  // a new stream numbers its records from 1
          next = steady::now();
        } else if (req->first == kRdtStop) {
          streaming = false;
        } else if (req->first == kRdtSetBias) {
          // The reading at this moment becomes the zero (before time zero: t < 0).
          const double t_now = started_once || fixed_epoch ? std::chrono::duration<double>(steady::now() - t0).count() : 0.0;
          bias = wrench_(t_now);
        }
      }
      continue;
    }
    if (!streaming || !have_client || steady::now() < next) continue;
    const double t = std::chrono::duration<double>(next - t0).count();
    next += period;
    ++ft_seq;
    if (o_.pause_at_s >= 0 && t >= o_.pause_at_s && t < o_.pause_at_s + o_.pause_for_s) {
      streaming = false;  // the sensor went away; the client must ask again
      continue;
    }
    ++rdt_seq;
    ++emitted;
    if (o_.garbage_every > 0 && emitted % static_cast<std::uint64_t>(o_.garbage_every) == 0) {
      const char junk[17] = "not an RDT recrd";
      ::sendto(fd_, junk, sizeof junk, 0, reinterpret_cast<sockaddr*>(&client), sizeof client);
    }
    if (o_.skip_every > 0 && emitted % static_cast<std::uint64_t>(o_.skip_every) == 0) continue;
    const auto w = wrench_(t);
    RdtRecord r;
    r.rdt_sequence = rdt_seq;
    r.ft_sequence = ft_seq;
    for (int k = 0; k < 6; ++k) {
      const double cpu = k < 3 ? o_.counts_per_force : o_.counts_per_torque;
      r.counts[k] = static_cast<std::int32_t>(std::lround((w[k] - bias[k]) * cpu));
    }
    const auto bytes = encode_rdt_record(r);
    const double t_send = o_.keep_send_log ? realtime_now() : 0.0;  // just before it leaves
    ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&client), sizeof client);
    ++sent_;
    if (o_.keep_send_log) {
      std::lock_guard<std::mutex> lock(log_mutex_);
      log_.emplace_back(rdt_seq, t_send);
    }
  }
}

// --- OpenIGTLink ----------------------------------------------------------------------------

IgtlServerPeer::IgtlServerPeer(const IgtlPeerOptions& options, PoseFunction pose, ImageFunction image)
    : o_(options), pose_(std::move(pose)), image_(std::move(image)) {
  listen_fd_ = bind_loopback(SOCK_STREAM, o_.port, &port_);
  if (::listen(listen_fd_, 4) != 0) throw RuntimeFailure("peer: cannot listen");
  thread_ = std::thread([this] { run(); });
}

IgtlServerPeer::~IgtlServerPeer() { stop(); }

void IgtlServerPeer::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  listen_fd_ = -1;
}

void IgtlServerPeer::run() {
  steady::time_point t0 = o_.epoch;
  bool have_t0 = o_.epoch != steady::time_point{};
  bool dropped_once = false, garbage_once = false;
  while (!stop_.load()) {
    pollfd pfd{listen_fd_, POLLIN, 0};
    if (::poll(&pfd, 1, 50) <= 0) continue;
    const int client = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (client < 0) continue;
    int one = 1;
    setsockopt(client, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    if (!have_t0) {
      t0 = steady::now();
      have_t0 = true;
    }
    serve(client, t0, dropped_once, garbage_once);
    ::close(client);
  }
}

bool IgtlServerPeer::serve(int client, steady::time_point t0, bool& dropped_once, bool& garbage_once) {
  const auto pose_period = std::chrono::duration<double>(1.0 / o_.pose_rate_hz);
  const double image_period = o_.image_rate_hz > 0 ? 1.0 / o_.image_rate_hz : 0.0;
  // Continue the schedule from "now" (after a reconnection the clock has moved on).
  const double t_start = std::chrono::duration<double>(steady::now() - t0).count();
  std::uint64_t k_pose = static_cast<std::uint64_t>(std::ceil(std::max(0.0, t_start) * o_.pose_rate_hz));
  std::uint64_t k_image = image_period > 0 ? static_cast<std::uint64_t>(std::ceil(std::max(0.0, t_start) / image_period)) : 0;
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(o_.image_width) * static_cast<std::size_t>(o_.image_height));
  std::uint64_t transforms = 0;
  while (!stop_.load()) {
    const double t_pose = k_pose * pose_period.count();
    const double t_image = image_period > 0 ? k_image * image_period : 1e300;
    const double t_next = std::min(t_pose, t_image);
    std::this_thread::sleep_until(t0 + std::chrono::duration_cast<steady::duration>(std::chrono::duration<double>(t_next)));
    if (stop_.load()) break;
    if (o_.drop_connection_at_s >= 0 && !dropped_once && t_next >= o_.drop_connection_at_s) {
      dropped_once = true;
      return false;
    }
    if (o_.garbage_at_s >= 0 && !garbage_once && t_next >= o_.garbage_at_s) {
      garbage_once = true;
      std::uint8_t junk[200];
      for (int i = 0; i < 200; ++i) junk[i] = static_cast<std::uint8_t>(i * 37 + 11);
      if (!send_all(client, junk, sizeof junk)) return false;
    }
    if (t_pose <= t_image) {
      ++k_pose;
      const auto T = pose_(t_pose);
      if (!T) continue;
      igtl::Matrix4x4 m;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m[r][c] = static_cast<float>(T->linear()(r, c));
        m[r][3] = static_cast<float>(T->translation()(r) * 1000.0);  // PLUS sends mm
      }
      m[3][0] = m[3][1] = m[3][2] = 0.0f;
      m[3][3] = 1.0f;
      igtl::MessageBase::Pointer msg;
      if (o_.use_tdata) {
        auto td = igtl::TrackingDataMessage::New();
        auto e = igtl::TrackingDataElement::New();
        e->SetName(o_.pose_name.c_str());
        e->SetType(igtl::TrackingDataElement::TYPE_6D);
        e->SetMatrix(m);
        td->AddTrackingDataElement(e);
        td->SetDeviceName("Tracker");
        msg = td;
      } else {
        auto tm = igtl::TransformMessage::New();
        tm->SetDeviceName(o_.pose_name.c_str());
        tm->SetMatrix(m);
        msg = tm;
      }
      stamp(msg);
      msg->Pack();
      ++transforms;
      if (o_.corrupt_crc_every_100 && transforms % 100 == 0) {
        static_cast<std::uint8_t*>(msg->GetPackBodyPointer())[3] ^= 0x5a;
      }
      if (!send_all(client, msg->GetPackPointer(), static_cast<std::size_t>(msg->GetPackSize()))) return false;
      ++poses_sent_;
      if (o_.send_status_messages && transforms % 10 == 0) {
        auto st = igtl::StatusMessage::New();
        st->SetDeviceName("Server");
        st->SetCode(igtl::StatusMessage::STATUS_OK);
        st->SetStatusString("ok");
        stamp(st);
        st->Pack();
        if (!send_all(client, st->GetPackPointer(), static_cast<std::size_t>(st->GetPackSize()))) return false;
      }
    } else {
      const std::uint64_t k = k_image++;
      if (o_.image_gate && !o_.image_gate(t_image)) continue;
      image_(t_image, k, pixels.data());
      auto im = igtl::ImageMessage::New();
      im->SetDimensions(o_.image_width, o_.image_height, 1);
      im->SetSpacing(static_cast<float>(o_.image_spacing_mm), static_cast<float>(o_.image_spacing_mm), 1.0f);
      im->SetScalarTypeToUint8();
      im->SetDeviceName(o_.image_name.c_str());
      im->AllocateScalars();
      std::memcpy(im->GetScalarPointer(), pixels.data(), pixels.size());
      stamp(im);
      im->Pack();
      if (!send_all(client, im->GetPackPointer(), static_cast<std::size_t>(im->GetPackSize()))) return false;
      ++images_sent_;
    }
  }
  return true;
}

}  // namespace robus::record
