#pragma once
// What every libFuzzer harness of robus shares (fuzz/README in docs/fuzzing.md): the rule that a
// reader either reads an input or refuses it the way every robus tool reports bad input
// (InputError or UsageError: the file named, exit 2), and a temporary file for the readers whose
// entry point takes a path, so that the harness calls exactly what the tools call.
//
// Anything else a reader lets out -- another exception type, a crash, a sanitizer report, a
// leak -- is a finding: the harness aborts so that libFuzzer keeps the input.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include <unistd.h>

#include "core/errors.h"
#include "core/log.h"

namespace robus::fuzz {

// What a reader did with one input: read it, or refused it with `refusal` (the message a tool
// prints, which must name `path`, the name the reader was given).
struct Outcome {
  bool read = false;
  std::string path;
  std::string refusal;
};

// A harness: one reader of outside data, called as the tools call it.
using HarnessFunction = Outcome (*)(const std::uint8_t* data, std::size_t size);
struct Harness {
  const char* name;
  HarnessFunction run;
};

// Every harness linked into this program (one in a libFuzzer program, all of them in the
// regression test of the ordinary build).
inline std::vector<Harness>& harnesses() {
  static std::vector<Harness> all;
  return all;
}
struct HarnessRegistration {
  HarnessRegistration(const char* name, HarnessFunction run) { harnesses().push_back({name, run}); }
};

// The fuzz input as a string (the readers' from-bytes entry points take one).
inline std::string input_bytes(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// Silences robus's log (a reader's warnings would flood the fuzzer's output); call once from
// LLVMFuzzerInitialize.
inline void quiet_logs() { log::set_level(log::Level::kError); }

// Runs `read` on the input named `path`; the outcome says whether it read the input or refused it
// as robus refuses bad input. Any other outcome aborts with the harness's name and what escaped.
template <class Read>
Outcome read_or_refuse(const char* harness, const std::string& path, Read&& read) {
  Outcome outcome;
  outcome.path = path;
  try {
    read();
    outcome.read = true;
  } catch (const InputError& e) {
    outcome.refusal = e.what();
  } catch (const UsageError& e) {
    outcome.refusal = e.what();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: a reader let out an exception that is not a clean refusal: %s\n", harness, e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "%s: a reader let out a non-standard exception\n", harness);
    std::abort();
  }
  return outcome;
}

// A temporary file holding the fuzz input, for readers that take a path. The name carries the
// process id (libFuzzer's -jobs/-fork workers each have their own) and the extension the reader
// recognises; the file is rewritten for every input and removed at exit.
class InputFile {
 public:
  explicit InputFile(const std::string& extension) {
    const char* dir = std::getenv("TMPDIR");
    path_ = std::string(dir && *dir ? dir : "/tmp") + "/robus-fuzz-" + std::to_string(::getpid()) + "." + extension;
  }
  ~InputFile() { std::remove(path_.c_str()); }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  // Writes the input; returns the path to give the reader.
  const std::string& write(const std::uint8_t* data, std::size_t size) {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f || (size && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) {
      std::perror(path_.c_str());
      std::abort();  // the harness cannot work, not a finding in robus
    }
    return path_;
  }

 private:
  std::string path_;
};

}  // namespace robus::fuzz

// Defines harness NAME: `ROBUS_FUZZ_HARNESS(pcd) { return ...; }` with `data` and `size` the input.
#define ROBUS_FUZZ_HARNESS(NAME)                                                                        \
  static robus::fuzz::Outcome robus_fuzz_##NAME(const std::uint8_t* data, std::size_t size);           \
  static const robus::fuzz::HarnessRegistration robus_fuzz_registration_##NAME(#NAME, robus_fuzz_##NAME); \
  static robus::fuzz::Outcome robus_fuzz_##NAME(const std::uint8_t* data, std::size_t size)
