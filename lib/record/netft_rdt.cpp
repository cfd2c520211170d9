#include "record/netft_rdt.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <regex>

#include "core/errors.h"

namespace robus::record {
namespace {

void put_be16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
void put_be32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (24 - 8 * i));
}
std::uint32_t get_be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | std::uint32_t{p[3]};
}

}  // namespace

std::array<std::uint8_t, 8> rdt_request(std::uint16_t command, std::uint32_t count) {
  std::array<std::uint8_t, 8> b{};
  put_be16(b.data(), kRdtHeader);
  put_be16(b.data() + 2, command);
  put_be32(b.data() + 4, count);
  return b;
}

std::optional<std::pair<std::uint16_t, std::uint32_t>> parse_rdt_request(const std::uint8_t* d, std::size_t n) {
  if (n != 8) return std::nullopt;
  const std::uint16_t header = static_cast<std::uint16_t>((d[0] << 8) | d[1]);
  if (header != kRdtHeader) return std::nullopt;
  return std::make_pair(static_cast<std::uint16_t>((d[2] << 8) | d[3]), get_be32(d + 4));
}

std::array<std::uint8_t, kRdtRecordSize> encode_rdt_record(const RdtRecord& r) {
  std::array<std::uint8_t, kRdtRecordSize> b{};
  put_be32(b.data(), r.rdt_sequence);
  put_be32(b.data() + 4, r.ft_sequence);
  put_be32(b.data() + 8, r.status);
  for (int i = 0; i < 6; ++i) put_be32(b.data() + 12 + 4 * i, static_cast<std::uint32_t>(r.counts[i]));
  return b;
}

std::size_t rdt_datagram_records(std::size_t size) {
  return size % kRdtRecordSize == 0 ? size / kRdtRecordSize : 0;
}

RdtRecord decode_rdt_record(const std::uint8_t* d) {
  RdtRecord r;
  r.rdt_sequence = get_be32(d);
  r.ft_sequence = get_be32(d + 4);
  r.status = get_be32(d + 8);
  for (int i = 0; i < 6; ++i) r.counts[i] = static_cast<std::int32_t>(get_be32(d + 12 + 4 * i));
  return r;
}

NetFtOptions parse_netft_url(const std::string& url) {
  static const std::regex re(R"(^netft://([^:/]+)(?::(\d+))?/?$)");
  std::smatch m;
  if (!std::regex_match(url, m, re)) throw UsageError("--ft " + url + ": expected netft://HOST[:PORT]");
  NetFtOptions o;
  o.host = m[1];
  if (m[2].matched) o.port = std::stoi(m[2]);
  if (o.port <= 0 || o.port > 65535) throw UsageError("--ft " + url + ": port out of range");
  return o;
}

NetFtClient::NetFtClient(const NetFtOptions& options) : o_(options) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  if (getaddrinfo(o_.host.c_str(), std::to_string(o_.port).c_str(), &hints, &res) != 0 || !res)
    throw RuntimeFailure("netft: cannot resolve " + o_.host);
  fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
  // connect() on UDP: send() goes to the sensor and only its datagrams are received.
  if (fd_ < 0 || ::connect(fd_, res->ai_addr, res->ai_addrlen) != 0) {
    freeaddrinfo(res);
    throw RuntimeFailure("netft: cannot open a UDP socket to " + o_.host + ": " + std::strerror(errno));
  }
  freeaddrinfo(res);
  int buf = 4 << 20;  // a few seconds of 1 kHz records in case the recorder stalls
  setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
  timeval tv{0, 100000};
  setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
}

NetFtClient::~NetFtClient() {
  if (fd_ >= 0) {
    send(kRdtStop);
    ::close(fd_);
  }
}

void NetFtClient::send(std::uint16_t command) {
  const auto req = rdt_request(command, 0);
  // Errors (ECONNREFUSED from an earlier ICMP) are not fatal: the sensor may come back.
  (void)::send(fd_, req.data(), req.size(), 0);
}

void NetFtClient::run(const RecordingContext& ctx, StreamCounters& c) {
  const std::string src = "ft";
  if (o_.bias_at_start) send(kRdtSetBias);
  send(kRdtStartRealtime);
  double last_rx = ctx.clock.now(), last_request = last_rx;
  bool silent = false, have_seq = false;
  std::uint32_t last_seq = 0;
  std::uint8_t buf[1500];
  while (!ctx.stop.load()) {
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    const double t = ctx.clock.now();
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR && errno != ECONNREFUSED)
        ctx.event(src, "error", std::string("receive failed: ") + std::strerror(errno));
      if (t - last_rx > kSilenceTimeoutS) {
        if (!silent) {
          silent = true;
          ++c.silences;
          ctx.event(src, "silence", "no data from the Net F/T for " + std::to_string(t - last_rx).substr(0, 4) +
                                        " s; re-requesting streaming");
        }
        if (t - last_request > kSilenceTimeoutS) {
          send(kRdtStartRealtime);
          last_request = t;
        }
      }
      continue;
    }
    const std::size_t records = rdt_datagram_records(static_cast<std::size_t>(n));
    if (records == 0) {
      ++c.garbage;
      continue;
    }
    for (std::size_t i = 0; i < records; ++i) {
      const RdtRecord r = decode_rdt_record(buf + i * kRdtRecordSize);
      if (have_seq) {
        if (r.rdt_sequence > last_seq + 1) c.dropped += r.rdt_sequence - last_seq - 1;
        if (r.rdt_sequence <= last_seq && !silent)
          ctx.event(src, "sequence", "RDT sequence restarted (" + std::to_string(last_seq) + " -> " +
                                         std::to_string(r.rdt_sequence) + ")");
      }
      if (silent) {
        silent = false;
        ++c.reconnects;
        ctx.event(src, "resumed", "Net F/T streaming again");
      }
      have_seq = true;
      last_seq = r.rdt_sequence;
      RawWrench w;
      w.t_host = t;
      w.t_device = std::numeric_limits<double>::quiet_NaN();
      w.sequence = r.rdt_sequence;
      w.status = r.status;
      for (int k = 0; k < 3; ++k) w.ft[k] = r.counts[k] / o_.counts_per_force;
      for (int k = 3; k < 6; ++k) w.ft[k] = r.counts[k] / o_.counts_per_torque;
      ctx.journal.add(w);
      ++c.samples;
      c.last_value = std::sqrt(w.ft[0] * w.ft[0] + w.ft[1] * w.ft[1] + w.ft[2] * w.ft[2]);
    }
    last_rx = t;
  }
}

}  // namespace robus::record
