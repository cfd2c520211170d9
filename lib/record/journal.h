#pragma once
// The recorder's crash-safe journal: an append-only file of checksummed records, written to
// disk by a background thread every `flush_interval_s` (0.1 s by default), so after a SIGKILL
// everything older than that is in the file (the kernel keeps what write() was given; an
// fdatasync every second bounds what a power cut can lose). A clean stop converts the journal
// into a session file (record/journal_to_session.h) and removes it; `record-freehand
// --recover` converts a journal left behind by a crash.
//
// File: the 8-byte magic "RBJRNL01", then records
//   uint32 type | uint32 payload length | payload | uint32 CRC-32 (zlib) of type+length+payload
// (little-endian, it is a local file). A reader stops at the first truncated or corrupt record
// and says where: that is the tail a crash can leave.
#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace robus::record {

inline constexpr char kJournalMagic[9] = "RBJRNL01";

enum class RecordType : std::uint32_t {
  kHeader = 1,      // JSON: configuration, calibration, clock
  kWrench = 2,      // RawWrench
  kPose = 3,        // RawPose
  kImage = 4,       // RawImage (pixels deflated)
  kAnnotation = 5,  // f64 t, then UTF-8 text
  kEvent = 6,       // f64 t, then JSON {"source","kind","message"}
  kStats = 7,       // JSON: final counters
};

// A force/torque reading in the sensor's own frame, already in N and N m.
struct RawWrench {
  double t_host = 0.0;     // s, host monotonic clock
  double t_device = 0.0;   // s, device clock; NaN when the device gives none (Net F/T)
  std::uint32_t sequence = 0;  // device sample counter (RDT sequence)
  std::uint32_t status = 0;    // device status word (0 = healthy)
  std::array<double, 6> ft{};  // Fx Fy Fz (N), Tx Ty Tz (N m), sensor frame, as the device reports
};

// A tracked pose of the marker (tool) in the tracker frame, metres.
struct RawPose {
  double t_host = 0.0;
  double t_device = 0.0;
  bool valid = false;
  std::array<double, 3> position{};       // m
  std::array<double, 4> orientation{1, 0, 0, 0};  // w x y z
};

struct RawImage {
  double t_host = 0.0;
  double t_device = 0.0;
  int width = 0, height = 0;
  double spacing_x_m = 0.0, spacing_y_m = 0.0;  // 0 = unknown (calibration supplies it)
  std::vector<std::uint8_t> pixels;             // height x width, 8-bit grey
  // As read back from a journal: the record's zlib stream of `pixels` (the bytes a deflate-
  // compressed HDF5 chunk holds, so the conversion stores them without compressing again).
  std::vector<std::uint8_t> deflated;
};

struct JournalOptions {
  double flush_interval_s = 0.1;   // data reaches the file at least this often
  double sync_interval_s = 1.0;    // fdatasync this often (power loss)
  int image_compression = 1;       // zlib level for image records (1 = fast)
};

class JournalWriter {
 public:
  // Creates `path` (refuses an existing file unless `overwrite`) and writes the header record.
  JournalWriter(const std::string& path, const nlohmann::json& header, const JournalOptions& options = {},
                bool overwrite = false);
  ~JournalWriter();  // close()
  JournalWriter(const JournalWriter&) = delete;
  JournalWriter& operator=(const JournalWriter&) = delete;

  // Thread safe; cheap (copies into a memory buffer the flusher thread writes out).
  void add(const RawWrench& w);
  void add(const RawPose& p);
  void add(const RawImage& img);
  void annotation(double t, const std::string& text);
  void event(double t, const std::string& source, const std::string& kind, const std::string& message);
  void stats(const nlohmann::json& counters);
  // Flush, sync and close the file. Idempotent.
  void close();
  const std::string& path() const { return path_; }
  std::uint64_t bytes_written() const { return bytes_written_.load(); }

 private:
  void append(RecordType type, const std::vector<std::uint8_t>& payload);
  void flusher();
  void write_out(std::vector<std::uint8_t>& buffer);

  std::string path_;
  JournalOptions options_;
  int fd_ = -1;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<std::uint8_t> pending_;
  bool stopping_ = false;
  std::thread thread_;
  std::atomic<std::uint64_t> bytes_written_{0};
  std::string write_error_;
};

struct JournalContents {
  nlohmann::json header;
  std::vector<RawWrench> wrenches;
  std::vector<RawPose> poses;
  std::vector<RawImage> images;
  struct Note {
    double t;
    std::string text;
  };
  std::vector<Note> annotations;
  std::vector<nlohmann::json> events;   // each with "t"
  nlohmann::json stats;                 // null when the recorder did not stop cleanly
  std::uint64_t records = 0;
  std::uint64_t bytes_used = 0;         // bytes of intact records (incl. magic)
  std::uint64_t bytes_total = 0;        // file size
  std::string tail_problem;             // "" when the file ends on a record boundary
};

// One record of a journal, as JournalReader::next() gives it: `type` says which member holds it.
struct JournalRecord {
  RecordType type = RecordType::kHeader;
  RawWrench wrench;
  RawPose pose;
  RawImage image;              // pixels reused from record to record
  JournalContents::Note note;  // kAnnotation
  nlohmann::json document;     // kHeader, kEvent (with "t"), kStats
};

// Reads a journal record by record, holding one record at a time (a journal of any length is
// converted in constant memory). Every record's CRC is checked; the reader stops at the first
// truncated or corrupt record and says why in tail_problem(): that is the tail a crash leaves.
class JournalReader {
 public:
  // Opens `path` and reads the header record. InputError (exit 2) when the file is not a journal
  // or does not begin with its header.
  explicit JournalReader(const std::string& path);
  ~JournalReader();
  JournalReader(const JournalReader&) = delete;
  JournalReader& operator=(const JournalReader&) = delete;

  const nlohmann::json& header() const { return header_; }
  // The next intact record of one of `wanted` (a bit mask of 1 << RecordType; 0 = every type).
  // Records of other types are checked but not decoded (images are not inflated). False at
  // the end of the intact records. InputError when a record passes its CRC but does not parse
  // (written by a different version).
  bool next(JournalRecord* record, std::uint32_t wanted = 0);

  std::uint64_t position() const { return position_; }        // bytes of intact records read so far
  std::uint64_t bytes_total() const { return bytes_total_; }  // file size
  std::uint64_t records() const { return records_; }          // intact records read, the header included
  const std::string& tail_problem() const { return tail_problem_; }
  const std::string& path() const { return path_; }

 private:
  bool read_exact(void* data, std::size_t n);
  void decode(std::uint32_t type, const std::uint8_t* payload, std::size_t size, JournalRecord* record);

  std::string path_;
  std::FILE* file_ = nullptr;
  nlohmann::json header_;
  std::vector<std::uint8_t> buffer_;
  std::uint64_t position_ = 0, bytes_total_ = 0, records_ = 0;
  std::string tail_problem_;
  bool ended_ = false;
};

inline constexpr std::uint32_t record_bit(RecordType type) { return 1u << static_cast<std::uint32_t>(type); }

// Reads every intact record into memory (tests and small journals; the recorder streams with
// JournalReader). InputError (exit 2) when the file is not a journal at all; a damaged tail is
// reported in tail_problem, not thrown.
JournalContents read_journal(const std::string& path);

}  // namespace robus::record
