#include "core/command.h"

#include <unistd.h>

#include <iostream>
#include <new>
#include <vector>

#include <H5Cpp.h>

#include "core/errors.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/provenance.h"
#include "robus_version.h"

namespace robus {

Command::Command(std::string name, std::string summary)
    : name_(std::move(name)), app_(std::move(summary), name_) {
  app_.set_version_flag("--version", std::string(name_) + " (robus) " + ROBUS_VERSION);
  app_.add_flag("--force", force_, "Overwrite existing output files");
  app_.add_flag("-q,--quiet", quiet_, "Only print warnings and errors; no progress bar");
  app_.add_flag("-v,--verbose", verbose_, "Print debugging messages");
  app_.footer(
      "Exit codes: 0 success, 1 runtime failure, 2 bad usage or input, 3 safety stop.\n"
      "Units in files are SI (m, s, N, rad) unless a foreign format says otherwise.");
}

void Command::add_output(const std::string& description, bool required,
                         const std::string& fallback) {
  auto* opt = app_.add_option("-o,--output", output_, description);
  if (required) {
    opt->required();
  } else {
    output_ = fallback;
    opt->capture_default_str();
  }
}

int Command::main(int argc, char** argv, const std::function<void()>& body) {
  log::set_prefix(name_);
  std::vector<std::string> args(argv, argv + argc);
  if (!args.empty()) args[0] = name_;
  set_provenance(name_, args);
  try {
    app_.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app_.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app_.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::CallForVersion&) {
    std::cout << app_.version() << "\n";
    return 0;
  } catch (const CLI::ParseError& e) {
    log::error(e.what());
    std::cerr << "Run '" << name_ << " --help' for usage.\n";
    return static_cast<int>(ExitCode::kBadInput);
  }
  if (quiet_) log::set_level(log::Level::kWarn);
  if (verbose_) log::set_level(log::Level::kDebug);
  ProgressBar::set_enabled(!quiet_ && ::isatty(STDERR_FILENO) != 0);
  // HDF5 prints its own error stack on every failed call; robus reports errors itself.
  H5::Exception::dontPrint();
  try {
    body();
    return 0;
  } catch (const Error& e) {
    log::error(e.what());
    return static_cast<int>(e.code());
  } catch (const CLI::Error& e) {
    log::error(e.what());
    return static_cast<int>(ExitCode::kBadInput);
  } catch (const H5::Exception& e) {
    log::error("HDF5: ", e.getDetailMsg());
    return static_cast<int>(ExitCode::kRuntimeFailure);
  } catch (const std::bad_alloc&) {
    log::error("out of memory");
    return static_cast<int>(ExitCode::kRuntimeFailure);
  } catch (const std::exception& e) {
    log::error(e.what());
    return static_cast<int>(ExitCode::kRuntimeFailure);
  }
}

}  // namespace robus
