#pragma once
// record-freehand's engine: runs the chosen sources (Net F/T or Redis F/T, OpenIGTLink tracker
// and images, OpenCV images) on their own threads, stamps every sample on one monotonic host
// clock, journals them crash-safely, takes narration lines from stdin, prints a live status
// line, and on stop converts the journal into a session file.
#include <atomic>
#include <chrono>
#include <vector>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "record/calibration.h"
#include "record/igtl_client.h"
#include "record/journal.h"
#include "record/journal_to_session.h"
#include "record/netft_rdt.h"
#include "record/opencv_source.h"
#include "record/redis_ft.h"

namespace robus::record {

struct RecorderOptions {
  std::string output;                       // SESSION.h5; the journal is OUTPUT + ".journal"
  bool force = false;
  std::optional<NetFtOptions> netft;
  std::optional<RedisFtOptions> redis;
  std::optional<IgtlOptions> igtl;          // poses and/or images
  std::optional<OpenCvSourceOptions> opencv;
  Calibration calibration;
  double duration_s = 0.0;                  // 0 = until stopped (signal)
  bool narration_from_stdin = true;
  // Narration spoken by a script instead of a person (--simulate): (seconds after
  // scripted_epoch, line), journaled exactly like typed lines.
  std::vector<std::pair<double, std::string>> scripted_narration;
  std::chrono::steady_clock::time_point scripted_epoch{};
  bool status_line = true;                  // on stderr
  JournalOptions journal;
  nlohmann::json configuration;             // recorded in /metadata/configuration
};

struct RecordingResult {
  ConversionReport report;
  nlohmann::json counters;                  // per stream: samples, dropped, garbage, ...
  double duration_s = 0.0;
  bool stopped_by_signal = false;
};

std::string journal_path_for(const std::string& output);

// The command line's device URLs, before they become sources.
struct SourceUrls {
  std::string ft;            // netft://HOST[:PORT] or redis://HOST[:PORT][/KEY_PREFIX]
  std::string tracker;       // igtl://HOST[:PORT]
  std::string probe_name = "ProbeToTracker";
  std::string images;        // igtl or opencv:DEVICE_OR_FILE
  std::string image_name;    // IMAGE device name filter ("" = any)
  bool bias = true;          // Net F/T: zero the sensor at start
};

// Fills the sources of `o` from the URLs (UsageError when one is malformed); the Net F/T counts
// per force/torque come from o.calibration.
void configure_sources(RecorderOptions& o, const SourceUrls& urls);

// Records until `external_stop` (set by a signal handler) or the duration, then converts the
// journal into the session by streaming. The journal stays behind if the conversion fails or a
// further SIGINT/SIGTERM interrupts it (core/stop_signals.h counts them).
RecordingResult record_freehand(const RecorderOptions& options, const std::atomic<bool>& external_stop);

// Converts a journal a crash left behind into a session file (streaming, record/journal_to_session.h),
// with a progress bar on stderr when `progress_bar`. A SIGINT/SIGTERM during the conversion stops
// it (RuntimeFailure) and leaves the journal as it was.
ConversionReport recover_journal(const std::string& journal, const std::string& output, bool force,
                                 bool progress_bar = true);

}  // namespace robus::record
