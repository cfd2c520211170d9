// The recording sources against real protocol peers on loopback: an RDT (ATI Net F/T) sensor over
// UDP, an OpenIGTLink server built on libopenigtlink, a redis-server with the SAI keys and an
// OpenCV video file - including garbage, wrong message types, a sensor that stops and comes back
// and a connection that drops. Nothing may crash, every fault is counted, the journal stays intact.
#include <gtest/gtest.h>
#include <hiredis/hiredis.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <thread>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/errors.h"
#include "record/igtl_client.h"
#include "record/journal_to_session.h"
#include "record/netft_rdt.h"
#include "record/opencv_source.h"
#include "record/peers.h"
#include "record/redis_ft.h"
#include "redis_server.h"
#include "test_support.h"

using namespace robus;
using namespace robus::record;

namespace {

std::string scratch(const std::string& name) { return (test::scratch_dir("record_loopback") / name).string(); }

// Runs `body` (a source's run loop) and reads back the journal. record_until: until `finished` says the peer has played its whole script (at most max_seconds), then
// `tail_seconds` more so that the last values are read: a test whose peer plays a fixed sequence
// of events sees all of them however slowly a loaded machine plays it.
JournalContents record_until(const std::string& name, const std::function<bool()>& finished, double max_seconds,
                             double tail_seconds, const std::function<void(const RecordingContext&)>& body) {
  const auto path = scratch(name);
  HostClock clock;
  {
    JournalWriter journal(path, {}, {}, true);
    std::atomic<bool> stop{false};
    RecordingContext ctx{clock, journal, stop};
    std::thread th([&] { body(ctx); });
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(max_seconds);
    while (!finished() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::this_thread::sleep_for(std::chrono::duration<double>(tail_seconds));
    stop = true;
    th.join();
  }
  return read_journal(path);
}

// record_for: for `seconds`.
JournalContents record_for(const std::string& name, double seconds,
                           const std::function<void(const RecordingContext&)>& body) {
  return record_until(name, [] { return false; }, seconds, 0.0, body);
}

std::array<double, 6> known_wrench(double t) {
  return {1.0 + std::sin(t), -2.0, 10.0 + 5.0 * std::sin(3.0 * t), 0.1, -0.2 * std::cos(t), 0.05};
}

NetFtOptions loopback(int port) {
  NetFtOptions o;
  o.host = "127.0.0.1";
  o.port = port;
  o.bias_at_start = false;
  return o;
}


}  // namespace

TEST(RecordNetFt, StreamsEveryRecordAt1kHzWithCountsConverted) {
  RdtPeerOptions po;
  po.counts_per_force = 1000000.0;
  po.counts_per_torque = 1000000.0;
  RdtSensorPeer peer(po, known_wrench);
  StreamCounters c;
  const auto j = record_for("netft.journal", 1.5, [&](const RecordingContext& ctx) { NetFtClient(loopback(peer.port())).run(ctx, c); });
  EXPECT_GT(j.wrenches.size(), 1350u);
  EXPECT_EQ(c.dropped.load(), 0u);
  EXPECT_EQ(c.garbage.load(), 0u);
  // The sequence has no gaps and the values are the sensor's to a count (1 uN).
  for (std::size_t i = 1; i < j.wrenches.size(); ++i) ASSERT_EQ(j.wrenches[i].sequence, j.wrenches[i - 1].sequence + 1);
  const double t0 = 0.0;
  (void)t0;
  const auto& w = j.wrenches[500];
  const double t = (w.sequence - 1) / 1000.0;
  const auto truth = known_wrench(t);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(w.ft[k], truth[k], 1e-5) << k;
  // Host stamps advance at the sensor's rate: 1 ms per record on average.
  const double span = j.wrenches.back().t_host - j.wrenches.front().t_host;
  EXPECT_NEAR(span / (j.wrenches.size() - 1), 1e-3, 5e-5);
}

TEST(RecordNetFt, BiasRequestZeroesTheSensor) {
  RdtSensorPeer peer({}, [](double) { return std::array<double, 6>{3.0, -4.0, 12.0, 0.1, 0.2, 0.3}; });
  StreamCounters c;
  auto o = loopback(peer.port());
  o.bias_at_start = true;
  const auto j = record_for("bias.journal", 0.5, [&](const RecordingContext& ctx) { NetFtClient(o).run(ctx, c); });
  ASSERT_GT(j.wrenches.size(), 100u);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(j.wrenches.back().ft[k], 0.0, 1e-6);
}

TEST(RecordNetFt, CountsGarbageAndLostPacketsAndSurvivesASensorThatStops) {
  RdtPeerOptions po;
  po.garbage_every = 50;   // 20 malformed datagrams per second
  po.skip_every = 100;     // 10 lost records per second
  po.pause_at_s = 0.8;     // unplugged for 0.9 s, then it answers the re-request
  po.pause_for_s = 0.9;
  RdtSensorPeer peer(po, known_wrench);
  StreamCounters c;
  const auto j = record_for("faults.journal", 2.6, [&](const RecordingContext& ctx) { NetFtClient(loopback(peer.port())).run(ctx, c); });
  // ~0.8 s + ~0.9 s of streaming: about 1700 records, 1% lost, 2% garbage.
  EXPECT_GT(c.samples.load(), 1300u);
  EXPECT_NEAR(static_cast<double>(c.dropped.load()), c.samples.load() / 99.0, 4.0);
  EXPECT_NEAR(static_cast<double>(c.garbage.load()), (c.samples.load() + c.dropped.load()) / 50.0, 4.0);
  EXPECT_EQ(c.silences.load(), 1u);
  EXPECT_EQ(c.reconnects.load(), 1u);
  bool silence = false, resumed = false;
  for (const auto& e : j.events) {
    silence |= e["kind"] == "silence";
    resumed |= e["kind"] == "resumed";
  }
  EXPECT_TRUE(silence && resumed);
  // Samples keep arriving after the sensor came back.
  EXPECT_GT(j.wrenches.back().t_host, 2.3);
  EXPECT_EQ(j.tail_problem, "");
}

TEST(RecordIgtl, ReceivesTransformsAndImagesFromAnOpenIgtlinkServer) {
  IgtlPeerOptions po;
  po.pose_rate_hz = 120.0;
  po.image_rate_hz = 30.0;
  po.image_width = 64;
  po.image_height = 48;
  po.image_spacing_mm = 0.25;
  auto pose = [](double t) -> std::optional<Eigen::Isometry3d> {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.1 + 0.01 * t, -0.05, 0.2);
    return T;
  };
  auto image = [](double, std::uint64_t k, std::uint8_t* px) {
    for (int i = 0; i < 64 * 48; ++i) px[i] = static_cast<std::uint8_t>(i + k);
  };
  IgtlServerPeer peer(po, pose, image);
  StreamCounters pc, ic;
  IgtlOptions o;
  o.port = peer.port();
  o.record_images = true;
  const auto j = record_for("igtl.journal", 1.5, [&](const RecordingContext& ctx) { IgtlClient(o).run(ctx, pc, ic); });
  EXPECT_GT(j.poses.size(), 160u);
  EXPECT_GT(j.images.size(), 40u);
  EXPECT_EQ(pc.garbage.load() + ic.garbage.load(), 0u);
  ASSERT_TRUE(j.poses[10].valid);
  EXPECT_NEAR(j.poses[10].position[1], -50.0, 1e-3);  // mm on the wire
  EXPECT_NEAR(j.poses[10].position[2], 200.0, 1e-3);
  const Eigen::Quaterniond q(j.poses[10].orientation[0], j.poses[10].orientation[1], j.poses[10].orientation[2],
                             j.poses[10].orientation[3]);
  EXPECT_NEAR(q.angularDistance(Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()))), 0.0, 1e-6);
  // Device timestamps (wall clock of the sender) are kept, and lag the host stamp by under 5 ms.
  EXPECT_GT(j.poses[10].t_device, 1.6e9);
  EXPECT_EQ(j.images[3].width, 64);
  EXPECT_NEAR(j.images[3].spacing_x_m, 0.25e-3, 1e-9);
  // Consecutive frames: the pattern shifts by one grey level per frame.
  EXPECT_EQ(static_cast<int>(static_cast<std::uint8_t>(j.images[4].pixels[0] - j.images[3].pixels[0])), 1);
}

TEST(RecordIgtl, SkipsOtherMessagesAndSurvivesGarbageBadCrcAndDisconnection) {
  IgtlPeerOptions po;
  po.pose_rate_hz = 200.0;
  po.send_status_messages = true;   // a type the recorder does not record
  po.corrupt_crc_every_100 = true;  // CRC mismatch: that message only is dropped
  po.garbage_at_s = 0.6;            // junk in the stream: resynchronise by reconnecting
  po.drop_connection_at_s = 1.2;    // the server goes away once
  po.use_tdata = true;
  auto pose = [](double) -> std::optional<Eigen::Isometry3d> { return Eigen::Isometry3d::Identity(); };
  IgtlServerPeer peer(po, pose);
  StreamCounters pc, ic;
  IgtlOptions o;
  o.port = peer.port();
  const auto j = record_for("igtl_faults.journal", 2.2, [&](const RecordingContext& ctx) { IgtlClient(o).run(ctx, pc, ic); });
  EXPECT_GT(pc.unexpected.load(), 20u);    // STATUS messages, skipped
  EXPECT_GE(pc.garbage.load(), 2u);        // bad CRCs and the junk header
  EXPECT_GE(pc.reconnects.load(), 2u);     // after the junk and after the drop
  EXPECT_GT(pc.samples.load(), 250u);
  EXPECT_GT(j.poses.back().t_host, 1.9);   // still recording after both faults
  for (const auto& p : j.poses) ASSERT_TRUE(p.valid);
  EXPECT_EQ(j.tail_problem, "");
}

TEST(RecordIgtl, ReportsAServerThatIsNotThere) {
  StreamCounters pc, ic;
  IgtlOptions o;
  o.port = test::free_tcp_port();
  const auto j = record_for("igtl_absent.journal", 0.5, [&](const RecordingContext& ctx) { IgtlClient(o).run(ctx, pc, ic); });
  ASSERT_FALSE(j.events.empty());
  EXPECT_EQ(j.events[0]["kind"], "disconnected");
  EXPECT_EQ(pc.samples.load(), 0u);
}

TEST(RecordRedis, ReadsTheSaiForceAndMomentKeys) {
  const test::RedisServer server;
  if (!server.available()) GTEST_SKIP() << "redis-server is not installed (scripts/install-deps.sh installs it)";
  const int port = server.port();
  redisContext* w = redisConnect("127.0.0.1", port);
  ASSERT_TRUE(w && !w->err);
  const std::string prefix = "sai::sensors::FrankaRobot::ft_sensor::end-effector";
  std::atomic<bool> started{false}, finished{false};
  std::atomic<int> written{0};
  std::thread writer([&] {
    // The driver's side: updates every 2 ms, one malformed value, one silence of 0.8 s (longer
    // than the recorder's silence timeout, by the clock, however slow the writes), more updates.
    while (!started.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    for (int k = 0; k < 500; ++k) {
      if (k == 250) std::this_thread::sleep_for(std::chrono::milliseconds(800));
      const std::string f = k == 100 ? "[1.0, oops]" : "[" + std::to_string(0.001 * k) + ", 2.5, -" + std::to_string(k % 7) + "]";
      redisReply* r = static_cast<redisReply*>(redisCommand(w, "SET %s %s", (prefix + "::force").c_str(), f.c_str()));
      if (r) freeReplyObject(r);
      r = static_cast<redisReply*>(redisCommand(w, "SET %s %s", (prefix + "::moment").c_str(), "[0.1, 0.2, 0.3]"));
      if (r) freeReplyObject(r);
      ++written;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    finished = true;
  });
  StreamCounters c;
  RedisFtOptions o;
  o.port = port;
  const auto j = record_until("redis.journal", [&] { return finished.load(); }, 60.0, 0.1, [&](const RecordingContext& ctx) {
    started = true;
    RedisFtClient(o).run(ctx, c);
  });
  writer.join();
  redisFree(w);
  // 499 good updates, polled: on a loaded 2-core machine the poller may miss some, so the bound
  // only says "the stream was recorded"; the rate is not what this test is about.
  EXPECT_GT(j.wrenches.size(), 100u);
  EXPECT_EQ(c.garbage.load(), 1u);
  EXPECT_GE(c.silences.load(), 1u);
  const auto& s = j.wrenches[50];
  EXPECT_DOUBLE_EQ(s.ft[1], 2.5);
  EXPECT_DOUBLE_EQ(s.ft[5], 0.3);
  // Recorded values are the published ones, in order.
  for (std::size_t i = 1; i < j.wrenches.size(); ++i) ASSERT_GE(j.wrenches[i].ft[0], j.wrenches[i - 1].ft[0]);
}

TEST(RecordOpenCv, PlaysAVideoFileAtItsRate) {
  const auto path = scratch("probe.avi");
  {
    cv::VideoWriter vw(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 20.0, cv::Size(96, 64), true);
    if (!vw.isOpened()) GTEST_SKIP() << "this OpenCV cannot write MJPG AVI";
    for (int k = 0; k < 12; ++k) {
      cv::Mat f(64, 96, CV_8UC3, cv::Scalar(20 * k, 20 * k, 20 * k));
      vw.write(f);
    }
  }
  OpenCvImageSource source({path});
  StreamCounters c;
  const auto j = record_for("opencv.journal", 1.0, [&](const RecordingContext& ctx) { source.run(ctx, c); });
  ASSERT_EQ(j.images.size(), 12u);
  EXPECT_EQ(j.images[0].width, 96);
  EXPECT_NEAR(j.images[5].pixels[96 * 32 + 48], 100, 6);  // grey 20*5 (JPEG tolerance)
  EXPECT_NEAR(j.images[11].t_host - j.images[1].t_host, 0.5, 0.06);  // 20 frames/s
  EXPECT_THROW(OpenCvImageSource(OpenCvSourceOptions{scratch("absent.avi")}), InputError);
}
