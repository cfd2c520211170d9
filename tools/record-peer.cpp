// record-peer: stand-in devices on loopback for testing and benchmarking record-freehand - an ATI
// Net F/T speaking RDT over UDP and a PLUS-like OpenIGTLink server (TRANSFORM/TDATA poses, IMAGE
// frames), with optional faults. Prints {"rdt_port","igtl_port"} when ready and the sent counts
// when done (stdout, one JSON line each).
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/command.h"
#include "core/errors.h"
#include "core/stop_signals.h"
#include "record/peers.h"
#include "volume/tracked_frames.h"

using namespace robus;


int main(int argc, char** argv) {
  Command cmd("record-peer", "Loopback Net F/T (RDT) and OpenIGTLink peers for record-freehand tests and benchmarks");
  auto& cli = cmd.cli();
  cmd.add_output("Where the two JSON lines go (- = stdout)", false, "-");
  record::RdtPeerOptions ro;
  record::IgtlPeerOptions io;
  io.image_rate_hz = 30.0;
  double duration = 0.0;
  std::string send_log;
  std::string frames_from;
  bool no_ft = false, no_igtl = false;
  cli.add_option("--rdt-port", ro.port, "UDP port of the Net F/T (0 = any free)")->capture_default_str();
  cli.add_option("--igtl-port", io.port, "TCP port of the OpenIGTLink server (0 = any free)")->capture_default_str();
  cli.add_option("--ft-rate", ro.rate_hz, "RDT records per second")->capture_default_str()->check(CLI::Range(1.0, 10000.0));
  cli.add_option("--pose-rate", io.pose_rate_hz, "Poses per second")->capture_default_str()->check(CLI::Range(1.0, 2000.0));
  cli.add_option("--image-rate", io.image_rate_hz, "Images per second (0 = none)")->capture_default_str()->check(CLI::Range(0.0, 200.0));
  cli.add_option("--image-width", io.image_width, "Image width (px)")->capture_default_str()->check(CLI::Range(8, 4096));
  cli.add_option("--image-height", io.image_height, "Image height (px)")->capture_default_str()->check(CLI::Range(8, 4096));
  cli.add_option("--frames-from", frames_from, "Send the frames of this PLUS sequence (.mha/.nrrd) in a loop instead of "
                                               "the moving pattern (sets the image size)");
  cli.add_option("--probe-name", io.pose_name, "TRANSFORM device name")->capture_default_str();
  cli.add_flag("--tdata", io.use_tdata, "Send TDATA instead of TRANSFORM");
  cli.add_flag("--status-messages", io.send_status_messages, "Interleave STATUS messages");
  cli.add_option("--garbage-every", ro.garbage_every, "A malformed RDT datagram after every N records");
  cli.add_option("--skip-every", ro.skip_every, "Lose every N-th RDT record");
  cli.add_option("--pause-at", ro.pause_at_s, "The F/T stops sending at this time (s) ...");
  cli.add_option("--pause-for", ro.pause_for_s, "... for this long (s)");
  cli.add_option("--igtl-garbage-at", io.garbage_at_s, "Write junk bytes into the OpenIGTLink stream at (s)");
  cli.add_option("--igtl-drop-at", io.drop_connection_at_s, "Close the OpenIGTLink connection at (s)");
  cli.add_flag("--igtl-bad-crc", io.corrupt_crc_every_100, "Corrupt the body of every 100th TRANSFORM");
  cli.add_flag("--no-ft", no_ft, "No Net F/T");
  cli.add_flag("--no-igtl", no_igtl, "No OpenIGTLink server");
  cli.add_option("--duration", duration, "Exit after S seconds (default: at SIGINT/SIGTERM)");
  cli.add_option("--send-log", send_log, "CSV of rdt_sequence,wall-clock send time (for latency)");

  return cmd.main(argc, argv, [&] {
    ro.keep_send_log = !send_log.empty();
    // Known signals: a slow sinusoidal load, a probe circling 5 cm at 0.2 Hz, a moving pattern
    // whose first 8 bytes carry the frame index (so lost frames can be counted).
    auto wrench = [](double t) {
      return std::array<double, 6>{2.0 * std::sin(t), -1.0 + std::cos(0.5 * t), 10.0 + 3.0 * std::sin(2.0 * t),
                                   0.05 * std::sin(t), 0.02, -0.01 * std::cos(t)};
    };
    auto pose = [](double t) -> std::optional<Eigen::Isometry3d> {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = Eigen::AngleAxisd(0.3 * std::sin(t), Eigen::Vector3d::UnitZ()).toRotationMatrix();
      T.translation() = Eigen::Vector3d(0.05 * std::cos(0.4 * M_PI * t), 0.05 * std::sin(0.4 * M_PI * t), 0.3);
      return T;
    };
    // Real frames (e.g. PLUS's 820x616 spine phantom sweep) compress as B-mode does; the pattern
    // compresses far better.
    std::shared_ptr<const volume::TrackedFrames> real;
    if (!frames_from.empty()) {
      real = std::make_shared<const volume::TrackedFrames>(volume::read_plus_sequence(frames_from));
      if (real->size() == 0) throw InputError(frames_from, "no frames");
      io.image_width = real->width;
      io.image_height = real->height;
    }
    const int w = io.image_width, h = io.image_height;
    auto image = [w, h, real](double, std::uint64_t k, std::uint8_t* px) {
      if (real) {
        std::memcpy(px, real->frame(k % real->size()), static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
      } else {
        for (int r = 0; r < h; ++r)
          for (int c = 0; c < w; ++c) px[r * w + c] = static_cast<std::uint8_t>((r + c + 3 * k) & 0xff);
      }
      std::memcpy(px, &k, sizeof k);
    };
    std::unique_ptr<record::RdtSensorPeer> ft;
    std::unique_ptr<record::IgtlServerPeer> igtl;
    if (!no_ft) ft = std::make_unique<record::RdtSensorPeer>(ro, wrench);
    if (!no_igtl) igtl = std::make_unique<record::IgtlServerPeer>(io, pose, io.image_rate_hz > 0 ? record::ImageFunction(image) : record::ImageFunction{});
    std::ofstream file;
    if (cmd.output() != "-") {
      file.open(cmd.output());
      if (!file) throw RuntimeFailure(cmd.output() + ": cannot write");
    }
    std::ostream& out = cmd.output() == "-" ? std::cout : file;
    out << nlohmann::json{{"rdt_port", ft ? ft->port() : 0}, {"igtl_port", igtl ? igtl->port() : 0}}.dump() << std::endl;
    const std::atomic<bool>& stop = stop_on_signals();
    const auto t0 = std::chrono::steady_clock::now();
    while (!stop.load() && (duration <= 0 || std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < duration))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (ft) ft->stop();
    if (igtl) igtl->stop();
    out << nlohmann::json{{"rdt_sent", ft ? ft->sent() : 0}, {"poses_sent", igtl ? igtl->poses_sent() : 0},
                                {"images_sent", igtl ? igtl->images_sent() : 0}}.dump() << std::endl;
    if (ft && !send_log.empty()) {
      std::ofstream log(send_log);
      log << "rdt_sequence,t_send_unix_s\n";
      log.precision(17);
      for (const auto& [seq, t] : ft->send_log()) log << seq << ',' << t << '\n';
    }
  });
}
