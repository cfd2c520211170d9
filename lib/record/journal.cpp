#include "record/journal.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

#include "core/errors.h"

namespace robus::record {
namespace {

template <typename T>
void put(std::vector<std::uint8_t>& b, const T& v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  b.insert(b.end(), p, p + sizeof(T));
}

void put_bytes(std::vector<std::uint8_t>& b, const void* data, std::size_t n) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  b.insert(b.end(), p, p + n);
}

// Bounds-checked reader of one payload.
class Cursor {
 public:
  Cursor(const std::uint8_t* data, std::size_t size) : p_(data), end_(data + size) {}
  template <typename T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  std::string rest() {
    std::string s(reinterpret_cast<const char*>(p_), static_cast<std::size_t>(end_ - p_));
    p_ = end_;
    return s;
  }
  const std::uint8_t* take(std::size_t n) {
    need(n);
    const auto* r = p_;
    p_ += n;
    return r;
  }
  std::size_t left() const { return static_cast<std::size_t>(end_ - p_); }

 private:
  void need(std::size_t n) {
    if (left() < n) throw std::runtime_error("record payload too short");
  }
  const std::uint8_t* p_;
  const std::uint8_t* end_;
};

}  // namespace

JournalWriter::JournalWriter(const std::string& path, const nlohmann::json& header, const JournalOptions& options,
                             bool overwrite)
    : path_(path), options_(options) {
  const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | (overwrite ? O_TRUNC : O_EXCL);
  fd_ = ::open(path.c_str(), flags, 0644);
  if (fd_ < 0) {
    if (errno == EEXIST)
      throw UsageError(path + ": a journal exists (a recording that did not finish?): recover it with "
                              "record-freehand --recover " + path + " -o SESSION.h5, or use --force");
    throw RuntimeFailure(path + ": cannot create journal: " + std::strerror(errno));
  }
  std::vector<std::uint8_t> magic(kJournalMagic, kJournalMagic + 8);
  write_out(magic);
  const std::string h = header.dump();
  append(RecordType::kHeader, std::vector<std::uint8_t>(h.begin(), h.end()));
  {
    std::vector<std::uint8_t> b;
    std::lock_guard<std::mutex> lock(mutex_);
    b.swap(pending_);
    write_out(b);
  }
  if (!write_error_.empty()) throw RuntimeFailure(path + ": " + write_error_);
  thread_ = std::thread([this] { flusher(); });
}

JournalWriter::~JournalWriter() {
  try {
    close();
  } catch (...) {
  }
}

void JournalWriter::append(RecordType type, const std::vector<std::uint8_t>& payload) {
  std::vector<std::uint8_t> rec;
  rec.reserve(payload.size() + 12);
  put(rec, static_cast<std::uint32_t>(type));
  put(rec, static_cast<std::uint32_t>(payload.size()));
  put_bytes(rec, payload.data(), payload.size());
  const auto crc = static_cast<std::uint32_t>(crc32(0L, rec.data(), static_cast<uInt>(rec.size())));
  put(rec, crc);
  std::lock_guard<std::mutex> lock(mutex_);
  pending_.insert(pending_.end(), rec.begin(), rec.end());
}

void JournalWriter::add(const RawWrench& w) {
  std::vector<std::uint8_t> b;
  b.reserve(72);
  put(b, w.t_host);
  put(b, w.t_device);
  put(b, w.sequence);
  put(b, w.status);
  for (double v : w.ft) put(b, v);
  append(RecordType::kWrench, b);
}

void JournalWriter::add(const RawPose& p) {
  std::vector<std::uint8_t> b;
  put(b, p.t_host);
  put(b, p.t_device);
  put(b, static_cast<std::uint8_t>(p.valid ? 1 : 0));
  for (double v : p.position) put(b, v);
  for (double v : p.orientation) put(b, v);
  append(RecordType::kPose, b);
}

void JournalWriter::add(const RawImage& img) {
  std::vector<std::uint8_t> b;
  put(b, img.t_host);
  put(b, img.t_device);
  put(b, static_cast<std::int32_t>(img.width));
  put(b, static_cast<std::int32_t>(img.height));
  put(b, img.spacing_x_m);
  put(b, img.spacing_y_m);
  uLongf packed = compressBound(static_cast<uLong>(img.pixels.size()));
  const std::size_t at = b.size();
  b.resize(at + packed);
  if (compress2(b.data() + at, &packed, img.pixels.data(), static_cast<uLong>(img.pixels.size()),
                options_.image_compression) != Z_OK)
    throw RuntimeFailure(path_ + ": cannot compress an image record");
  b.resize(at + packed);
  append(RecordType::kImage, b);
}

void JournalWriter::annotation(double t, const std::string& text) {
  std::vector<std::uint8_t> b;
  put(b, t);
  put_bytes(b, text.data(), text.size());
  append(RecordType::kAnnotation, b);
}

void JournalWriter::event(double t, const std::string& source, const std::string& kind, const std::string& message) {
  std::vector<std::uint8_t> b;
  put(b, t);
  const std::string j = nlohmann::json{{"source", source}, {"kind", kind}, {"message", message}}.dump();
  put_bytes(b, j.data(), j.size());
  append(RecordType::kEvent, b);
}

void JournalWriter::stats(const nlohmann::json& counters) {
  const std::string j = counters.dump();
  append(RecordType::kStats, std::vector<std::uint8_t>(j.begin(), j.end()));
}

void JournalWriter::write_out(std::vector<std::uint8_t>& buffer) {
  std::size_t done = 0;
  while (done < buffer.size()) {
    const ssize_t n = ::write(fd_, buffer.data() + done, buffer.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      write_error_ = std::string("write failed: ") + std::strerror(errno);
      return;
    }
    done += static_cast<std::size_t>(n);
  }
  bytes_written_ += done;
  buffer.clear();
}

void JournalWriter::flusher() {
  using clock = std::chrono::steady_clock;
  auto last_sync = clock::now();
  std::vector<std::uint8_t> buffer;
  for (;;) {
    bool stop;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait_for(lock, std::chrono::duration<double>(options_.flush_interval_s), [&] { return stopping_; });
      buffer.swap(pending_);
      stop = stopping_;
    }
    write_out(buffer);
    if (clock::now() - last_sync > std::chrono::duration<double>(options_.sync_interval_s)) {
      ::fdatasync(fd_);
      last_sync = clock::now();
    }
    if (stop) return;
  }
}

void JournalWriter::close() {
  if (fd_ < 0) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  std::vector<std::uint8_t> rest;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    rest.swap(pending_);
  }
  write_out(rest);
  ::fdatasync(fd_);
  ::close(fd_);
  fd_ = -1;
  if (!write_error_.empty()) throw RuntimeFailure(path_ + ": " + write_error_);
}

JournalReader::JournalReader(const std::string& path) : path_(path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw InputError(path, std::string("cannot open: ") + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError(path, "is a directory");
  file_ = std::fopen(path.c_str(), "rb");
  if (!file_) throw InputError(path, std::string("cannot open: ") + std::strerror(errno));
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
  bytes_total_ = static_cast<std::uint64_t>(st.st_size);
  char magic[8];
  if (!read_exact(magic, 8) || std::memcmp(magic, kJournalMagic, 8) != 0) {
    std::fclose(file_);
    file_ = nullptr;
    throw InputError(path, "not a robus recording journal (bad magic)");
  }
  position_ = 8;
  JournalRecord first;
  if (!next(&first, record_bit(RecordType::kHeader)) || first.type != RecordType::kHeader || records_ != 1) {
    std::fclose(file_);
    file_ = nullptr;
    throw InputError(path, "journal has no header record");
  }
  header_ = std::move(first.document);
}

JournalReader::~JournalReader() {
  if (file_) std::fclose(file_);
}

bool JournalReader::read_exact(void* data, std::size_t n) {
  return n == 0 || std::fread(data, 1, n, file_) == n;
}

bool JournalReader::next(JournalRecord* record, std::uint32_t wanted) {
  while (!ended_) {
    const std::uint64_t left = bytes_total_ - std::min(bytes_total_, position_);
    if (left == 0) break;
    if (left < 12) {
      tail_problem_ = "truncated record header at byte " + std::to_string(position_);
      break;
    }
    std::uint8_t head[8];
    std::uint32_t type, len;
    if (!read_exact(head, 8)) {
      tail_problem_ = "truncated record header at byte " + std::to_string(position_);
      break;
    }
    std::memcpy(&type, head, 4);
    std::memcpy(&len, head + 4, 4);
    if (left - 12 < len) {
      tail_problem_ = "truncated record at byte " + std::to_string(position_);
      break;
    }
    buffer_.resize(static_cast<std::size_t>(len) + 4);
    if (!read_exact(buffer_.data(), buffer_.size())) {
      tail_problem_ = "truncated record at byte " + std::to_string(position_);
      break;
    }
    std::uint32_t crc;
    std::memcpy(&crc, buffer_.data() + len, 4);
    uLong expect = crc32(0L, head, 8);
    expect = crc32(expect, buffer_.data(), len);
    if (crc != static_cast<std::uint32_t>(expect)) {
      tail_problem_ = "corrupt record (CRC mismatch) at byte " + std::to_string(position_);
      break;
    }
    const std::uint64_t at = position_;
    position_ += 12 + static_cast<std::uint64_t>(len);
    ++records_;
    if (wanted != 0 && (type >= 32 || !(wanted & (1u << type)))) {
      if (type < static_cast<std::uint32_t>(RecordType::kHeader) || type > static_cast<std::uint32_t>(RecordType::kStats))
        throw InputError(path_, "record at byte " + std::to_string(at) + ": unknown record type " + std::to_string(type));
      continue;
    }
    try {
      decode(type, buffer_.data(), len, record);
    } catch (const std::exception& e) {
      // A record that passed its CRC but does not parse was written by a different version.
      throw InputError(path_, "record at byte " + std::to_string(at) + ": " + e.what());
    }
    return true;
  }
  ended_ = true;
  return false;
}

void JournalReader::decode(std::uint32_t type, const std::uint8_t* payload, std::size_t size, JournalRecord* out) {
  Cursor c(payload, size);
  out->type = static_cast<RecordType>(type);
  switch (out->type) {
    case RecordType::kHeader:
    case RecordType::kStats:
      out->document = nlohmann::json::parse(c.rest());
      break;
    case RecordType::kWrench: {
      RawWrench& w = out->wrench;
      w.t_host = c.get<double>();
      w.t_device = c.get<double>();
      w.sequence = c.get<std::uint32_t>();
      w.status = c.get<std::uint32_t>();
      for (auto& v : w.ft) v = c.get<double>();
      break;
    }
    case RecordType::kPose: {
      RawPose& p = out->pose;
      p.t_host = c.get<double>();
      p.t_device = c.get<double>();
      p.valid = c.get<std::uint8_t>() != 0;
      for (auto& v : p.position) v = c.get<double>();
      for (auto& v : p.orientation) v = c.get<double>();
      break;
    }
    case RecordType::kImage: {
      RawImage& img = out->image;
      img.t_host = c.get<double>();
      img.t_device = c.get<double>();
      img.width = c.get<std::int32_t>();
      img.height = c.get<std::int32_t>();
      img.spacing_x_m = c.get<double>();
      img.spacing_y_m = c.get<double>();
      if (img.width <= 0 || img.height <= 0 || img.width > 16384 || img.height > 16384)
        throw std::runtime_error("image record with impossible size");
      uLongf n = static_cast<uLongf>(img.width) * static_cast<uLongf>(img.height);
      img.pixels.resize(n);
      const std::size_t packed = c.left();
      const std::uint8_t* stream = c.take(packed);
      if (uncompress(img.pixels.data(), &n, stream, static_cast<uLong>(packed)) != Z_OK || n != img.pixels.size())
        throw std::runtime_error("image record does not inflate to its size");
      img.deflated.assign(stream, stream + packed);
      break;
    }
    case RecordType::kAnnotation:
      out->note.t = c.get<double>();
      out->note.text = c.rest();
      break;
    case RecordType::kEvent: {
      const double t = c.get<double>();
      out->document = nlohmann::json::parse(c.rest());
      out->document["t"] = t;
      break;
    }
    default:
      throw std::runtime_error("unknown record type " + std::to_string(type));
  }
}

JournalContents read_journal(const std::string& path) {
  JournalReader reader(path);
  JournalContents j;
  j.header = reader.header();
  JournalRecord r;
  while (reader.next(&r)) {
    switch (r.type) {
      case RecordType::kHeader: j.header = r.document; break;
      case RecordType::kWrench: j.wrenches.push_back(r.wrench); break;
      case RecordType::kPose: j.poses.push_back(r.pose); break;
      case RecordType::kImage: j.images.push_back(r.image); break;
      case RecordType::kAnnotation: j.annotations.push_back(r.note); break;
      case RecordType::kEvent: j.events.push_back(r.document); break;
      case RecordType::kStats: j.stats = r.document; break;
    }
  }
  j.records = reader.records();
  j.bytes_used = reader.position();
  j.bytes_total = reader.bytes_total();
  j.tail_problem = reader.tail_problem();
  return j;
}

}  // namespace robus::record
