#include "record/recorder.h"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <iostream>
#include <sstream>
#include <thread>
#include <vector>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/stop_signals.h"
#include "io/session.h"

namespace robus::record {
namespace {

// Reads narration lines from fd 0 without blocking the stop (poll with a timeout).
void narration_loop(const RecordingContext& ctx) {
  std::string pending;
  char buf[512];
  while (!ctx.stop.load()) {
    pollfd pfd{0, POLLIN, 0};
    const int r = ::poll(&pfd, 1, 100);
    if (r <= 0) continue;
    const ssize_t n = ::read(0, buf, sizeof buf);
    if (n <= 0) return;  // stdin closed: no more narration (the recording goes on)
    const double t = ctx.clock.now();
    pending.append(buf, static_cast<std::size_t>(n));
    std::size_t nl;
    while ((nl = pending.find('\n')) != std::string::npos) {
      std::string line = pending.substr(0, nl);
      pending.erase(0, nl + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) continue;
      ctx.journal.annotation(t, line);
      log::info("narration at ", t, " s: ", line);
    }
  }
}

std::string rate(std::uint64_t now, std::uint64_t before, double dt) {
  std::ostringstream os;
  os.precision(0);
  os << std::fixed << (dt > 0 ? (now - before) / dt : 0.0);
  return os.str();
}

}  // namespace

std::string journal_path_for(const std::string& output) { return output + ".journal"; }

void configure_sources(RecorderOptions& o, const SourceUrls& u) {
  if (!u.ft.empty()) {
    if (u.ft.rfind("netft://", 0) == 0) {
      o.netft = parse_netft_url(u.ft);
      o.netft->counts_per_force = o.calibration.counts_per_force;
      o.netft->counts_per_torque = o.calibration.counts_per_torque;
      o.netft->bias_at_start = u.bias;
    } else if (u.ft.rfind("redis://", 0) == 0) {
      o.redis = parse_redis_url(u.ft);
    } else {
      throw UsageError("--ft " + u.ft + ": expected netft://HOST[:PORT] or redis://HOST[:PORT][/KEY_PREFIX]");
    }
  }
  if (!u.tracker.empty()) {
    if (u.tracker.rfind("igtl://", 0) != 0) throw UsageError("--tracker " + u.tracker + ": expected igtl://HOST[:PORT]");
    o.igtl = parse_igtl_url(u.tracker);
    o.igtl->probe_name = u.probe_name;
  }
  if (u.images == "igtl") {
    if (!o.igtl) throw UsageError("--images igtl takes the images from the --tracker connection: give --tracker igtl://...");
    o.igtl->record_images = true;
    o.igtl->image_name = u.image_name;
  } else if (u.images.rfind("opencv:", 0) == 0 && u.images.size() > 7) {
    o.opencv = OpenCvSourceOptions{u.images.substr(7)};
  } else if (!u.images.empty()) {
    throw UsageError("--images " + u.images + ": expected igtl or opencv:DEVICE_OR_FILE");
  }
  o.configuration = {{"tool", "record-freehand"}, {"ft", u.ft}, {"tracker", u.tracker},
                     {"probe_name", o.igtl ? o.igtl->probe_name : ""}, {"images", u.images}, {"simulate", false}};
}

namespace {

// `signals_before`: the SIGINT/SIGTERM count (core/stop_signals.h) that does not stop the
// conversion; any signal beyond it does, and the journal stays.
ConversionOptions conversion_options(bool progress_bar, std::uint64_t signals_before) {
  // The frames keep the journal's zlib streams (level 1) as their HDF5 chunks: nothing is compressed twice.
  ConversionOptions c;
  c.interrupted = [signals_before] { return stop_signal_count() > signals_before; };
  if (progress_bar) {
    auto bar = std::make_shared<std::unique_ptr<ProgressBar>>();
    c.progress = [bar](std::uint64_t done, std::uint64_t total) {
      const auto mb = [](std::uint64_t bytes) { return static_cast<std::size_t>(bytes / 1000000); };
      if (!*bar) *bar = std::make_unique<ProgressBar>("converting the journal (MB)", std::max<std::size_t>(1, mb(total)));
      (*bar)->set(std::min(mb(done), std::max<std::size_t>(1, mb(total))));
      if (done >= total) (*bar)->finish();
    };
  }
  return c;
}

ConversionReport convert_logged(const std::string& journal, const std::string& output, bool force, bool progress_bar,
                                std::uint64_t signals_before) {
  log::info("converting the journal ", journal, " into ", output);
  const auto start = std::chrono::steady_clock::now();
  const std::clock_t cpu_start = std::clock();  // the sources' threads have ended: this is the conversion's
  ConversionReport report = convert_journal(journal, output, force, conversion_options(progress_bar, signals_before));
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  report.cpu_seconds = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  return report;
}

}  // namespace

ConversionReport recover_journal(const std::string& journal, const std::string& output, bool force, bool progress_bar) {
  check_output_writable(output, force);
  // Any signal from here on stops the conversion.
  return convert_logged(journal, output, force, progress_bar, stop_signal_count());
}

RecordingResult record_freehand(const RecorderOptions& o, const std::atomic<bool>& external_stop) {
  if (o.output.empty() || o.output == "-") throw UsageError("record-freehand writes an HDF5 session: give -o SESSION.h5");
  if (file_extension(o.output) != "h5") throw UsageError(o.output + ": output must end in .h5");
  check_output_writable(o.output, o.force);
  if (!o.netft && !o.redis && !o.igtl && !o.opencv) throw UsageError("no input: give --ft, --tracker, --images or --simulate");

  // Signals arriving while recording: the first ends the recording, a second one (at any time
  // after, even before the conversion begins) stops the conversion.
  const std::uint64_t signals_at_start = stop_signal_count();
  HostClock clock;
  nlohmann::json header;
  header["configuration"] = o.configuration;
  header["calibration"] = o.calibration.to_json();
  header["clock"] = {{"host_clock", "CLOCK_MONOTONIC, zero at the start of recording"},
                     {"realtime_at_zero_s", clock.realtime_at_zero()}};
  // Net F/T reports the load on the sensor; the SAI keys the force on the environment.
  header["ft_force_sign"] = o.redis ? 1.0 : -1.0;
  const std::string journal_path = journal_path_for(o.output);
  JournalWriter journal(journal_path, header, o.journal, o.force);

  std::atomic<bool> stop{false};
  RecordingContext ctx{clock, journal, stop};
  StreamCounters ft_c, pose_c, image_c;
  std::vector<std::thread> threads;
  std::vector<std::string> failures;
  std::mutex failure_mutex;
  auto guarded = [&](const std::string& name, std::function<void()> body) {
    threads.emplace_back([&, name, body] {
      try {
        body();
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        failures.push_back(name + ": " + e.what());
        ctx.event(name, "failed", e.what());
      }
    });
  };

  // Sockets are opened here, before the threads, so setup errors stop the tool at once.
  std::unique_ptr<NetFtClient> netft;
  if (o.netft) netft = std::make_unique<NetFtClient>(*o.netft);
  std::unique_ptr<OpenCvImageSource> cv_source;
  if (o.opencv) cv_source = std::make_unique<OpenCvImageSource>(*o.opencv);
  if (netft) guarded("ft", [&] { netft->run(ctx, ft_c); });
  if (o.redis) guarded("ft", [&] { RedisFtClient(*o.redis).run(ctx, ft_c); });
  if (o.igtl) guarded("igtl", [&] { IgtlClient(*o.igtl).run(ctx, pose_c, image_c); });
  if (cv_source) guarded("images", [&] { cv_source->run(ctx, image_c); });
  std::thread narration;
  if (o.narration_from_stdin) narration = std::thread([&] { narration_loop(ctx); });

  std::size_t next_line = 0;
  const bool tty = ::isatty(2);
  double last_status = 0.0;
  std::uint64_t f0 = 0, p0 = 0, i0 = 0;
  RecordingResult result;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const double t = clock.now();
    if (external_stop.load()) {
      result.stopped_by_signal = true;
      break;
    }
    if (o.duration_s > 0 && t >= o.duration_s) break;
    while (next_line < o.scripted_narration.size() &&
           std::chrono::steady_clock::now() >= o.scripted_epoch + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                   std::chrono::duration<double>(o.scripted_narration[next_line].first))) {
      journal.annotation(t, o.scripted_narration[next_line].second);
      ++next_line;
    }
    // Status: twice a second on a terminal, every 10 s in a log.
    const double every = tty ? 0.5 : 10.0;
    if (o.status_line && t - last_status >= every) {
      const double dt = t - last_status;
      std::ostringstream os;
      os.precision(1);
      os << std::fixed << "t " << t << " s | ft " << rate(ft_c.samples, f0, dt) << " Hz |F| "
         << ft_c.last_value.load() << " N | pose " << rate(pose_c.samples, p0, dt) << " Hz | img "
         << rate(image_c.samples, i0, dt) << " Hz | dropped " << ft_c.dropped.load() + pose_c.dropped.load()
         << " | bad " << ft_c.garbage.load() + pose_c.garbage.load() + image_c.garbage.load() << " | "
         << journal.bytes_written() / 1000000 << " MB";
      if (tty) std::fprintf(stderr, "\r%s\033[K", os.str().c_str());
      else log::info(os.str());
      f0 = ft_c.samples;
      p0 = pose_c.samples;
      i0 = image_c.samples;
      last_status = t;
    }
  }
  if (o.status_line && tty) std::fprintf(stderr, "\n");
  result.duration_s = clock.now();
  stop = true;
  for (auto& th : threads) th.join();
  if (narration.joinable()) narration.join();
  netft.reset();  // sends the RDT stop request

  result.counters = {{"ft", ft_c.to_json()}, {"pose", pose_c.to_json()}, {"images", image_c.to_json()}};
  journal.stats({{"duration_s", result.duration_s}, {"counters", result.counters},
                 {"stopped_by_signal", result.stopped_by_signal}});
  journal.close();

  // The journal goes only once the session is in place: a failed, interrupted or killed
  // conversion leaves it for --recover.
  // The signal that ended the recording (when one did; `external_stop` may be another flag) does
  // not stop the conversion; one more, even one that came with it, does.
  const std::uint64_t signals_before =
      std::min(stop_signal_count(), signals_at_start + (result.stopped_by_signal ? 1 : 0));
  result.report = convert_logged(journal_path, o.output, o.force, o.status_line, signals_before);
  std::remove(journal_path.c_str());
  if (!failures.empty()) throw RuntimeFailure("a source failed (the session was written): " + failures.front());
  return result;
}

}  // namespace robus::record
