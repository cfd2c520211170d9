#pragma once
// The command layer shared by every robus tool (in the spirit of MRtrix3's commands).
//
// A tool declares its usage on cli(), then hands its body to main():
//
//   int main(int argc, char** argv) {
//     robus::Command cmd("pod-extract", "Contact force direction by POD");
//     cmd.add_output("OUT: .h5 or .csv");
//     ... cmd.cli().add_option(...);
//     return cmd.main(argc, argv, [&] { run(cmd); });
//   }
//
// It supplies --help, --version, -o/--output, --force, --quiet and --verbose, maps CLI11 parse
// errors and robus::Error exceptions to the documented exit codes, sets the log prefix and the
// process provenance, and turns progress bars on only for a terminal.
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace robus {

class Command {
 public:
  Command(std::string name, std::string summary);

  CLI::App& cli() { return app_; }
  const std::string& name() const { return name_; }

  // Declare -o/--output. With required=false the default is `fallback` ("-" = stdout).
  void add_output(const std::string& description, bool required = true,
                  const std::string& fallback = "-");
  const std::string& output() const { return output_; }
  bool force() const { return force_; }
  bool quiet() const { return quiet_; }

  // Parse argv, run `body`, return the process exit code. Never throws.
  int main(int argc, char** argv, const std::function<void()>& body);

 private:
  std::string name_;
  CLI::App app_;
  std::string output_;
  bool force_ = false;
  bool quiet_ = false;
  bool verbose_ = false;
};

}  // namespace robus
