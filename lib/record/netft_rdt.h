#pragma once
// ATI Net F/T over RDT (Raw Data Transfer, UDP, port 49152). Request: uint16 0x1234, uint16
// command, uint32 sample count (big-endian; 2 = start real-time streaming, 0 = stop, 0x42 =
// set software bias; count 0 = stream until stopped). Record: uint32 rdt_sequence, uint32
// ft_sequence, uint32 status, int32 Fx Fy Fz Tx Ty Tz in counts (36 bytes; with RDT buffering
// several records arrive in one datagram). Counts divide by the calibration's counts per
// force / torque. RDT carries no timestamp: the host stamp is taken at reception and the
// sequence numbers are kept.
#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "record/source.h"

namespace robus::record {

inline constexpr std::uint16_t kRdtHeader = 0x1234;
inline constexpr std::uint16_t kRdtStop = 0x0000;
inline constexpr std::uint16_t kRdtStartRealtime = 0x0002;
inline constexpr std::uint16_t kRdtSetBias = 0x0042;
inline constexpr int kRdtPort = 49152;
inline constexpr std::size_t kRdtRecordSize = 36;

struct RdtRecord {
  std::uint32_t rdt_sequence = 0, ft_sequence = 0, status = 0;
  std::array<std::int32_t, 6> counts{};
};

std::array<std::uint8_t, 8> rdt_request(std::uint16_t command, std::uint32_t count = 0);
// Parses one request; nullopt when it is not a valid 8-byte RDT request.
std::optional<std::pair<std::uint16_t, std::uint32_t>> parse_rdt_request(const std::uint8_t* data, std::size_t size);
std::array<std::uint8_t, kRdtRecordSize> encode_rdt_record(const RdtRecord& r);
// Decodes the 36 bytes at `data` (the caller has checked they are there).
RdtRecord decode_rdt_record(const std::uint8_t* data);
// How many records a received datagram of `size` bytes holds (RDT buffering packs several into
// one); 0 when the size is not a positive multiple of 36 bytes: garbage, nothing in it is used.
std::size_t rdt_datagram_records(std::size_t size);

struct NetFtOptions {
  std::string host = "192.168.1.1";
  int port = kRdtPort;
  double counts_per_force = 1000000.0;
  double counts_per_torque = 1000000.0;
  bool bias_at_start = true;       // zero the sensor (probe off the skin!) before streaming
};

// Parses "netft://HOST[:PORT]". UsageError when malformed.
NetFtOptions parse_netft_url(const std::string& url);

class NetFtClient {
 public:
  explicit NetFtClient(const NetFtOptions& options);
  ~NetFtClient();
  // Streams into the journal until ctx.stop; re-requests streaming when the sensor goes quiet.
  void run(const RecordingContext& ctx, StreamCounters& counters);

 private:
  void send(std::uint16_t command);
  NetFtOptions o_;
  int fd_ = -1;
};

}  // namespace robus::record
