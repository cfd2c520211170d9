// Harness netft_rdt: ATI Net F/T RDT datagrams as NetFtClient::run takes them (records counted by
// rdt_datagram_records, each decoded by decode_rdt_record) and requests (parse_rdt_request).
// Beyond not crashing, every decoded record must encode back to the bytes it came from.
#include <cstring>

#include "fuzz_support.h"
#include "record/netft_rdt.h"

ROBUS_FUZZ_HARNESS(netft_rdt) {
  robus::fuzz::Outcome outcome;
  outcome.path = "datagram";
  (void)robus::record::parse_rdt_request(data, size);
  const std::size_t records = robus::record::rdt_datagram_records(size);
  for (std::size_t i = 0; i < records; ++i) {
    const std::uint8_t* bytes = data + i * robus::record::kRdtRecordSize;
    const auto encoded = robus::record::encode_rdt_record(robus::record::decode_rdt_record(bytes));
    if (std::memcmp(encoded.data(), bytes, encoded.size()) != 0) {
      std::fprintf(stderr, "netft_rdt: record %zu does not encode back to its bytes\n", i);
      std::abort();
    }
  }
  outcome.read = records > 0;
  if (!outcome.read) outcome.refusal = "datagram: not a whole number of RDT records (counted as garbage)";
  return outcome;
}
