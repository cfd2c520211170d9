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
#include "core/whole_file.h"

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

JournalContents read_journal(const std::string& path) {
  const std::string file = read_whole_file(path);
  // The records are unsigned bytes to the CRC and the cursor.
  const auto* const data = reinterpret_cast<const std::uint8_t*>(file.data());
  const std::size_t size = file.size();
  JournalContents j;
  j.bytes_total = size;
  if (size < 8 || std::memcmp(data, kJournalMagic, 8) != 0)
    throw InputError(path, "not a robus recording journal (bad magic)");
  std::size_t pos = 8;
  bool have_header = false;
  while (pos < size) {
    if (size - pos < 12) {
      j.tail_problem = "truncated record header at byte " + std::to_string(pos);
      break;
    }
    std::uint32_t type, len;
    std::memcpy(&type, data + pos, 4);
    std::memcpy(&len, data + pos + 4, 4);
    if (size - pos - 12 < len) {
      j.tail_problem = "truncated record at byte " + std::to_string(pos);
      break;
    }
    std::uint32_t crc;
    std::memcpy(&crc, data + pos + 8 + len, 4);
    if (crc != static_cast<std::uint32_t>(crc32(0L, data + pos, 8 + len))) {
      j.tail_problem = "corrupt record (CRC mismatch) at byte " + std::to_string(pos);
      break;
    }
    Cursor c(data + pos + 8, len);
    try {
      switch (static_cast<RecordType>(type)) {
        case RecordType::kHeader:
          j.header = nlohmann::json::parse(c.rest());
          have_header = true;
          break;
        case RecordType::kWrench: {
          RawWrench w;
          w.t_host = c.get<double>();
          w.t_device = c.get<double>();
          w.sequence = c.get<std::uint32_t>();
          w.status = c.get<std::uint32_t>();
          for (auto& v : w.ft) v = c.get<double>();
          j.wrenches.push_back(w);
          break;
        }
        case RecordType::kPose: {
          RawPose p;
          p.t_host = c.get<double>();
          p.t_device = c.get<double>();
          p.valid = c.get<std::uint8_t>() != 0;
          for (auto& v : p.position) v = c.get<double>();
          for (auto& v : p.orientation) v = c.get<double>();
          j.poses.push_back(p);
          break;
        }
        case RecordType::kImage: {
          RawImage img;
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
          if (uncompress(img.pixels.data(), &n, c.take(packed), static_cast<uLong>(packed)) != Z_OK ||
              n != img.pixels.size())
            throw std::runtime_error("image record does not inflate to its size");
          j.images.push_back(std::move(img));
          break;
        }
        case RecordType::kAnnotation: {
          const double t = c.get<double>();
          j.annotations.push_back({t, c.rest()});
          break;
        }
        case RecordType::kEvent: {
          const double t = c.get<double>();
          auto e = nlohmann::json::parse(c.rest());
          e["t"] = t;
          j.events.push_back(e);
          break;
        }
        case RecordType::kStats:
          j.stats = nlohmann::json::parse(c.rest());
          break;
        default:
          throw std::runtime_error("unknown record type " + std::to_string(type));
      }
    } catch (const std::exception& e) {
      // A record that passed its CRC but does not parse was written by a different version.
      throw InputError(path, "record at byte " + std::to_string(pos) + ": " + e.what());
    }
    ++j.records;
    pos += 12 + len;
  }
  j.bytes_used = pos;
  if (!have_header) throw InputError(path, "journal has no header record");
  return j;
}

}  // namespace robus::record
