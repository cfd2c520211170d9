#pragma once
// Error types of robus and the exit code each maps to.
//
// Tools never call exit() themselves: they throw one of these and the command layer
// (core/command.h) prints the message and returns the documented exit code:
//   0 success, 1 runtime failure, 2 bad usage or input, 3 safety stop.
#include <stdexcept>
#include <string>

namespace robus {

enum class ExitCode : int { kSuccess = 0, kRuntimeFailure = 1, kBadInput = 2, kSafetyStop = 3 };

class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const noexcept { return code_; }

 private:
  ExitCode code_;
};

// Bad command-line usage (unknown option, missing argument, conflicting flags). Exit 2.
class UsageError : public Error {
 public:
  explicit UsageError(const std::string& message) : Error(ExitCode::kBadInput, message) {}
};

// A file that cannot be used as input: the message always names the file. Exit 2.
class InputError : public Error {
 public:
  InputError(const std::string& path, const std::string& problem)
      : Error(ExitCode::kBadInput, path + ": " + problem), path_(path), problem_(problem) {}
  const std::string& path() const noexcept { return path_; }
  const std::string& problem() const noexcept { return problem_; }

 private:
  std::string path_;
  std::string problem_;
};

// Something that should have worked did not (I/O failure, numerical failure). Exit 1.
class RuntimeFailure : public Error {
 public:
  explicit RuntimeFailure(const std::string& message) : Error(ExitCode::kRuntimeFailure, message) {}
};

// Motion was stopped by a safety check. Exit 3; the recorded session must survive.
class SafetyStop : public Error {
 public:
  explicit SafetyStop(const std::string& message) : Error(ExitCode::kSafetyStop, message) {}
};

}  // namespace robus
