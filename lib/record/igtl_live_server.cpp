#include "record/igtl_live_server.h"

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

#include <openigtlink/igtlImageMessage.h>
#include <openigtlink/igtlTransformMessage.h>

#include "core/errors.h"
#include "core/log.h"
#include "record/socket_io.h"

namespace robus::record {
namespace {

constexpr int kIdlePollMs = 5;  // how long the sender waits for sockets before looking at the queues

int listen_on(const std::string& host, int port, int* bound_port) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE;
  addrinfo* res = nullptr;
  const std::string where = host + ":" + std::to_string(port);
  if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res) != 0 || !res)
    throw UsageError("OpenIGTLink server: cannot resolve the address " + host);
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    freeaddrinfo(res);
    throw RuntimeFailure("OpenIGTLink server: cannot create a socket");
  }
  int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const bool ok = ::bind(fd, res->ai_addr, res->ai_addrlen) == 0 && ::listen(fd, 8) == 0;
  freeaddrinfo(res);
  if (!ok) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw UsageError("OpenIGTLink server: cannot listen on " + where + ": " + why);
  }
  sockaddr_in a{};
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  *bound_port = ntohs(a.sin_port);
  return fd;
}

void set_timestamp(igtl::MessageBase* m, double t) {
  const double sec = std::floor(std::max(0.0, t));
  const double frac = std::max(0.0, t) - sec;
  m->SetTimeStamp(static_cast<unsigned int>(sec),
                  static_cast<unsigned int>(std::min(4294967295.0, frac * 4294967296.0)));
}

void to_igtl(const Eigen::Matrix4d& m, igtl::Matrix4x4& out) {
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[r][c] = static_cast<float>(m(r, c));
}

}  // namespace

nlohmann::json IgtlLiveCounters::to_json() const {
  return {{"transforms_queued", transforms_queued.load()}, {"images_queued", images_queued.load()},
          {"transforms_dropped", transforms_dropped.load()}, {"images_dropped", images_dropped.load()},
          {"transforms_sent", transforms_sent.load()},     {"images_sent", images_sent.load()},
          {"clients_accepted", clients_accepted.load()},   {"clients_dropped", clients_dropped.load()}};
}

Eigen::Matrix4d igtl_image_matrix(const Eigen::Matrix4d& image_to_reference, int width, int height,
                                  double spacing_x_m, double spacing_y_m) {
  const Eigen::Matrix3d R = image_to_reference.topLeftCorner<3, 3>();
  const Eigen::Vector3d i = R.col(0).normalized(), j = R.col(1).normalized();
  Eigen::Vector3d k = R.col(2);
  k = k.norm() > 1e-9 ? Eigen::Vector3d(k.normalized()) : Eigen::Vector3d(i.cross(j).normalized());
  // image_to_reference is rigid (the spacing is separate), so one pixel along i is spacing_x.
  const Eigen::Vector3d first_pixel_mm = 1e3 * image_to_reference.block<3, 1>(0, 3);
  const Eigen::Vector3d centre_mm = first_pixel_mm + i * (1e3 * spacing_x_m * 0.5 * (width - 1)) +
                                    j * (1e3 * spacing_y_m * 0.5 * (height - 1));
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 1>(0, 0) = i;
  m.block<3, 1>(0, 1) = j;
  m.block<3, 1>(0, 2) = k;
  m.block<3, 1>(0, 3) = centre_mm;
  return m;
}

IgtlLiveServer::IgtlLiveServer(const IgtlLiveOptions& options)
    : o_(options),
      poses_(std::max<std::size_t>(1, options.pose_slots), [] { return PoseSlot{}; }),
      frames_(std::max<std::size_t>(1, options.frame_slots), [&options] {
        FrameSlot s;
        s.pixels.assign(static_cast<std::size_t>(std::max(0, options.frame_width)) *
                            static_cast<std::size_t>(std::max(0, options.frame_height)),
                        0);
        return s;
      }) {
  if (o_.port < 0 || o_.port > 65535) throw UsageError("OpenIGTLink server: port out of range");
  if (!(o_.pose_rate_hz >= 0.0)) throw UsageError("OpenIGTLink server: the pose rate must not be negative");
  listen_fd_ = listen_on(o_.host, o_.port, &port_);
  thread_ = std::thread([this] { run(); });
}

IgtlLiveServer::~IgtlLiveServer() { stop(); }

void IgtlLiveServer::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  listen_fd_ = -1;
}

void IgtlLiveServer::publish_pose(double t, const Eigen::Isometry3d& probe_in_reference) {
  // A pose every 1/rate of controller time is plenty for a viewer; the rest never enter the queue.
  if (o_.pose_rate_hz > 0.0 && t - last_pose_t_ < 1.0 / o_.pose_rate_hz - 1e-9) return;
  PoseSlot* s = poses_.claim();
  if (!s) {
    ++counters_.transforms_dropped;
    return;
  }
  last_pose_t_ = t;
  s->t = t;
  s->pose = probe_in_reference.matrix();
  poses_.commit();
  ++counters_.transforms_queued;
}

void IgtlLiveServer::publish_frame(const arm::UltrasoundFrame& frame, const Eigen::Isometry3d& probe_in_reference) {
  const std::size_t bytes = static_cast<std::size_t>(std::max(0, frame.width)) * std::max(0, frame.height);
  FrameSlot* s = frame.pixels && bytes > 0 ? frames_.claim() : nullptr;
  if (!s || bytes > s->pixels.size()) {
    ++counters_.images_dropped;
    return;
  }
  s->t = frame.t;
  s->width = frame.width;
  s->height = frame.height;
  s->spacing_x_m = frame.spacing_x_m;
  s->spacing_y_m = frame.spacing_y_m;
  s->image_to_reference = probe_in_reference.matrix() * frame.image_to_probe;
  std::memcpy(s->pixels.data(), frame.pixels, bytes);
  frames_.commit();
  ++counters_.images_queued;
}

void IgtlLiveServer::run() {
  std::vector<int> clients;
  for (;;) {
    // Read stop first: once it is seen, everything the producer queued before it is visible.
    const bool stopping = stop_.load();
    service_sockets(clients, stopping ? 0 : kIdlePollMs);
    send_queued(clients);
    if (stopping) break;
  }
  for (int fd : clients) ::close(fd);
  clients_ = 0;
}

void IgtlLiveServer::service_sockets(std::vector<int>& clients, int timeout_ms) {
  std::vector<pollfd> fds;
  fds.push_back({listen_fd_, POLLIN, 0});
  for (int fd : clients) fds.push_back({fd, POLLIN, 0});
  if (::poll(fds.data(), fds.size(), timeout_ms) <= 0) return;
  std::vector<int> keep;
  for (std::size_t n = 1; n < fds.size(); ++n) {
    bool open = true;
    if (fds[n].revents & (POLLIN | POLLHUP | POLLERR)) {
      // Clients may send queries or status messages: read and ignore them; 0 bytes is a hang-up.
      std::uint8_t scratch[4096];
      const ssize_t k = ::recv(fds[n].fd, scratch, sizeof scratch, MSG_DONTWAIT);
      open = k > 0 || (k < 0 && (errno == EAGAIN || errno == EINTR));
    }
    if (open) {
      keep.push_back(fds[n].fd);
    } else {
      ::close(fds[n].fd);
      log::info("OpenIGTLink: a client disconnected");
    }
  }
  if (fds[0].revents & POLLIN) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd >= 0) {
      int one = 1;
      setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      timeval tv{};
      tv.tv_sec = static_cast<time_t>(o_.send_timeout_s);
      tv.tv_usec = static_cast<suseconds_t>((o_.send_timeout_s - std::floor(o_.send_timeout_s)) * 1e6);
      setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
      keep.push_back(fd);
      ++counters_.clients_accepted;
      log::info("OpenIGTLink: a client connected (", keep.size(), " now)");
    }
  }
  clients = std::move(keep);
  clients_ = static_cast<int>(clients.size());
}

std::uint64_t IgtlLiveServer::broadcast(std::vector<int>& clients, const void* data, std::size_t bytes) {
  std::uint64_t delivered = 0;
  for (auto it = clients.begin(); it != clients.end();) {
    if (send_all(*it, data, bytes)) {
      ++delivered;
      ++it;
      continue;
    }
    // Part of a message may have gone out: that stream is out of step, so the client goes.
    ::close(*it);
    it = clients.erase(it);
    ++counters_.clients_dropped;
    log::warn("OpenIGTLink: dropped a client that stopped taking data");
  }
  clients_ = static_cast<int>(clients.size());
  return delivered;
}

void IgtlLiveServer::send_queued(std::vector<int>& clients) {
  igtl::TransformMessage::Pointer tm = igtl::TransformMessage::New();
  tm->SetDeviceName(o_.transform_name.c_str());
  while (PoseSlot* s = poses_.front()) {
    Eigen::Matrix4d m = s->pose;
    m.block<3, 1>(0, 3) *= 1e3;  // PLUS and Slicer work in mm
    igtl::Matrix4x4 g;
    to_igtl(m, g);
    const double t = s->t;
    poses_.pop();
    if (clients.empty()) continue;
    tm->SetMatrix(g);
    set_timestamp(tm, t + o_.timestamp_offset_s);
    tm->Pack();
    counters_.transforms_sent += broadcast(clients, tm->GetPackPointer(), static_cast<std::size_t>(tm->GetPackSize()));
  }
  while (FrameSlot* s = frames_.front()) {
    if (clients.empty()) {
      frames_.pop();
      continue;
    }
    igtl::ImageMessage::Pointer im = igtl::ImageMessage::New();
    im->SetDimensions(s->width, s->height, 1);
    im->SetSpacing(static_cast<float>(1e3 * s->spacing_x_m), static_cast<float>(1e3 * s->spacing_y_m), 1.0f);
    im->SetScalarTypeToUint8();
    im->SetDeviceName(o_.image_name.c_str());
    igtl::Matrix4x4 g;
    to_igtl(igtl_image_matrix(s->image_to_reference, s->width, s->height, s->spacing_x_m, s->spacing_y_m), g);
    im->SetMatrix(g);
    im->AllocateScalars();
    std::memcpy(im->GetScalarPointer(), s->pixels.data(), static_cast<std::size_t>(s->width) * s->height);
    set_timestamp(im, s->t + o_.timestamp_offset_s);
    frames_.pop();  // the slot is free again once its pixels are in the message
    im->Pack();
    counters_.images_sent += broadcast(clients, im->GetPackPointer(), static_cast<std::size_t>(im->GetPackSize()));
  }
}

}  // namespace robus::record
