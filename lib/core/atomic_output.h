#pragma once
// Atomic output files: write to a temporary file beside the target, rename on success.
// A failed or interrupted tool leaves no partial output behind.
#include <string>

namespace robus {

// Refuses (UsageError, exit 2) when `path` exists and `force` is false. "-" is stdout and
// has no temporary file.
class AtomicOutput {
 public:
  AtomicOutput(std::string path, bool force);
  ~AtomicOutput();  // removes the temporary file unless commit() succeeded
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  const std::string& path() const { return path_; }
  // Where to write: a temporary file in the target's directory.
  const std::string& temp_path() const { return temp_path_; }
  bool is_stdout() const { return path_ == "-"; }
  // Rename the temporary file onto the target.
  void commit();

 private:
  std::string path_;
  std::string temp_path_;
  bool committed_ = false;
};

// Check up front (before long work) that an output may be written.
void check_output_writable(const std::string& path, bool force);

// Write a whole text (JSON, CSV) atomically, or to stdout for "-".
void write_text_output(const std::string& path, const std::string& text, bool force);

// Lower-case extension without the dot ("h5", "csv"); "" when none.
std::string file_extension(const std::string& path);

}  // namespace robus
