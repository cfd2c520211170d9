// OpenIGTLink for a running scan, against peers on loopback (port 0):
// - the image source (record/igtl_image_source.h) fed by an OpenIGTLink server built on
//   libopenigtlink (record::IgtlServerPeer): frames arrive whole, numbered, with their spacing,
//   another size is skipped, a garbage burst and a dropped connection are recovered from;
// - the live server (record/igtl_live_server.h) read by a client built only on libopenigtlink
//   (tests/igtl_test_client.h): CRCs pass, names, the transform equals the pose in mm, the image
//   pixels, size, spacing and matrix place every pixel where it was;
// - neither the source's latest() nor the server's publish_* allocates (they run in the cycle).
// Waits are on conditions (with generous deadlines that only turn a hang into a failure), never
// on the clock.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include <Eigen/Geometry>

#include "allocation_counter.h"
#include "core/errors.h"
#include "core/spsc_ring.h"
#include "igtl_test_client.h"
#include "record/igtl_image_source.h"
#include "record/igtl_live_server.h"
#include "record/peers.h"

using namespace robus;
using namespace robus::record;

namespace {

// Polls `ready` until it holds or `deadline_s` of wall time passed (then the test fails).
template <typename F>
bool wait_for(F ready, double deadline_s = 20.0) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                            std::chrono::duration<double>(deadline_s));
  while (!ready()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

// Frame k of the peer: pixel (row, col) = (k + 3 row + 7 col) mod 256, so a frame tells its number.
void pattern(double, std::uint64_t k, std::uint8_t* px, int w, int h) {
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) px[r * w + c] = static_cast<std::uint8_t>((k + 3 * r + 7 * c) & 0xff);
}

// The frame number a pattern frame carries, or -1 when its pixels are not one pattern frame.
int pattern_number(const arm::UltrasoundFrame& f) {
  const int k = f.pixels[0];
  for (int r = 0; r < f.height; ++r)
    for (int c = 0; c < f.width; ++c)
      if (f.pixels[r * f.width + c] != static_cast<std::uint8_t>((k + 3 * r + 7 * c) & 0xff)) return -1;
  return k;
}

IgtlPeerOptions image_peer(int w, int h, double image_rate_hz) {
  IgtlPeerOptions po;
  po.pose_rate_hz = 40.0;  // TRANSFORMs interleaved: the source skips them
  po.image_rate_hz = image_rate_hz;
  po.image_width = w;
  po.image_height = h;
  po.image_spacing_mm = 0.2;
  return po;
}

std::optional<Eigen::Isometry3d> still(double) { return Eigen::Isometry3d::Identity(); }

Eigen::Isometry3d pose_of(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.translation() = p;
  return T;
}

}  // namespace

TEST(SpscRing, RefusesWhenFullAndHandsOverInOrder) {
  SpscRing<int> ring(3, [] { return 0; });
  EXPECT_EQ(ring.capacity(), 3u);
  EXPECT_EQ(ring.front(), nullptr);
  for (int i = 1; i <= 3; ++i) {
    int* s = ring.claim();
    ASSERT_NE(s, nullptr);
    *s = 10 * i;
    ring.commit();
  }
  EXPECT_EQ(ring.claim(), nullptr);  // full: the producer drops
  for (int i = 1; i <= 2; ++i) {
    ASSERT_NE(ring.front(), nullptr);
    EXPECT_EQ(*ring.front(), 10 * i);
    ring.pop();
  }
  *ring.claim() = 40;  // wraps round
  ring.commit();
  EXPECT_EQ(*ring.front(), 30);
  ring.pop();
  EXPECT_EQ(*ring.front(), 40);
  ring.pop();
  EXPECT_EQ(ring.front(), nullptr);
}

TEST(RecordIgtlImageSource, ParsesItsOptions) {
  const IgtlImageOptions o = parse_igtl_image_url("igtl://scanner.local:18945");
  EXPECT_EQ(o.host, "scanner.local");
  EXPECT_EQ(o.port, 18945);
  EXPECT_EQ(parse_igtl_image_url("igtl://10.0.0.2").port, kIgtlPort);
  EXPECT_THROW(parse_igtl_image_url("http://x"), UsageError);
  EXPECT_THROW(parse_igtl_image_url("igtl://x:70000"), UsageError);
  EXPECT_EQ(parse_image_size("820x616", "--image-size"), std::make_pair(820, 616));
  EXPECT_THROW(parse_image_size("820*616", "--image-size"), UsageError);
  EXPECT_THROW(parse_image_size("0x616", "--image-size"), UsageError);
  IgtlImageOptions no_clock;
  EXPECT_THROW(IgtlImageSource{no_clock}, UsageError);
}

TEST(RecordIgtlImageSource, DeliversNumberedFramesWithTheirSpacingAndSkipsOtherSizes) {
  const int W = 64, H = 48;
  IgtlServerPeer peer(image_peer(W, H, 60.0), still,
                      [&](double t, std::uint64_t k, std::uint8_t* px) { pattern(t, k, px, W, H); });
  IgtlImageOptions o;
  o.port = peer.port();
  o.width = W;
  o.height = H;
  o.rate_hz = 60.0;
  o.image_to_probe(0, 3) = -0.0064;  // the calibration is passed through
  std::atomic<int> clock_reads{0};
  o.now = [&] { return 100.0 + ++clock_reads; };  // the controller's clock, read at each arrival
  IgtlImageSource source(o);
  const arm::UltrasoundStreamInfo info = source.stream_info();
  EXPECT_TRUE(info.present);
  EXPECT_EQ(info.width, W);
  EXPECT_EQ(info.height, H);
  EXPECT_EQ(info.rate_hz, 60.0);

  // Poll like the cycle does; every frame seen must be whole, and numbered as the peer numbered it.
  arm::UltrasoundFrame f;
  std::uint64_t last_index = 0;
  double last_t = -1.0;
  int distinct = 0, first_offset = -1;
  ASSERT_TRUE(wait_for([&] {
    if (source.latest(f) && f.index != last_index) {
      EXPECT_GT(f.index, last_index);
      EXPECT_GT(f.t, last_t);
      EXPECT_GE(f.t, 101.0);
      EXPECT_EQ(f.width, W);
      EXPECT_EQ(f.height, H);
      EXPECT_DOUBLE_EQ(f.spacing_x_m, static_cast<double>(0.2f) * 1e-3);  // the IMAGE's float spacing, mm -> m
      EXPECT_DOUBLE_EQ(f.spacing_y_m, static_cast<double>(0.2f) * 1e-3);
      EXPECT_EQ(f.image_to_probe(0, 3), -0.0064);
      // Whole frames only, and one index per frame: the peer's frame number k and the
      // source's index keep a fixed offset (no frame lost, none counted twice).
      const int k = pattern_number(f);
      if (k < 0) {
        ADD_FAILURE() << "frame " << f.index << " is not one whole frame of the peer";
        return true;
      }
      const int offset = static_cast<int>((static_cast<std::uint64_t>(k) + 256 - (f.index & 0xff)) & 0xff);
      if (first_offset < 0) first_offset = offset;
      EXPECT_EQ(offset, first_offset);
      last_index = f.index;
      last_t = f.t;
      ++distinct;
    }
    return distinct >= 20;
  }));
  EXPECT_GE(source.counters().frames.load(), last_index);
  EXPECT_GT(source.counters().unexpected.load(), 0u);  // the TRANSFORMs
  EXPECT_EQ(source.counters().skipped.load(), 0u);
  EXPECT_EQ(source.counters().garbage.load(), 0u);
  // The cycle's call allocates nothing.
  {
    test::AllocationCounter counter;
    for (int i = 0; i < 1000; ++i) source.latest(f);
    EXPECT_EQ(counter.count(), 0u);
  }
  source.stop();
  peer.stop();

  // A scanner sending another size than announced: nothing reaches the scan, every IMAGE is counted.
  IgtlServerPeer other(image_peer(80, 60, 60.0), still,
                       [&](double t, std::uint64_t k, std::uint8_t* px) { pattern(t, k, px, 80, 60); });
  o.port = other.port();
  IgtlImageSource wrong(o);
  ASSERT_TRUE(wait_for([&] { return wrong.counters().skipped.load() >= 5; }));
  EXPECT_EQ(wrong.counters().frames.load(), 0u);
  EXPECT_FALSE(wrong.latest(f));
}

TEST(RecordIgtlImageSource, RecoversFromAGarbageBurstAndADroppedConnection) {
  const int W = 32, H = 24;
  IgtlPeerOptions po = image_peer(W, H, 100.0);
  po.garbage_at_s = 0.3;           // junk bytes mid-stream: a broken header, so reconnect
  po.drop_connection_at_s = 0.6;   // then the peer hangs up: reconnect again
  IgtlServerPeer peer(po, still, [&](double t, std::uint64_t k, std::uint8_t* px) { pattern(t, k, px, W, H); });
  IgtlImageOptions o;
  o.port = peer.port();
  o.width = W;
  o.height = H;
  o.now = [] { return 0.5; };
  IgtlImageSource source(o);
  ASSERT_TRUE(wait_for([&] { return source.counters().reconnects.load() >= 2; }));
  const std::uint64_t before = source.counters().frames.load();
  ASSERT_TRUE(wait_for([&] { return source.counters().frames.load() >= before + 10; }));
  EXPECT_GE(source.counters().garbage.load(), 1u);
  arm::UltrasoundFrame f;
  ASSERT_TRUE(source.latest(f));
  EXPECT_GE(f.index, before + 10);
  EXPECT_GE(pattern_number(f), 0);  // whole frames only, after the recovery too
}

TEST(RecordIgtlLive, ALibopenigtlinkClientReceivesThePoseInMmAndTheSliceWhereItWas) {
  IgtlLiveOptions lo;
  lo.port = 0;
  lo.pose_rate_hz = 0.0;  // every pose
  lo.frame_width = 40;
  lo.frame_height = 30;
  lo.timestamp_offset_s = 1.7e9;
  IgtlLiveServer server(lo);
  ASSERT_GT(server.port(), 0);

  const int want_transforms = 3, want_images = 2;
  test::IgtlReceived got;
  std::thread client([&] {
    got = test::igtl_receive("127.0.0.1", server.port(), 20.0, 20.0, true, [&](const test::IgtlReceived& r) {
      return static_cast<int>(r.transforms.size()) >= want_transforms && static_cast<int>(r.images.size()) >= want_images;
    });
  });
  ASSERT_TRUE(wait_for([&] { return server.clients() == 1; }));

  // Poses of a probe over the phantom (base frame, m), and two frames taken at the last two.
  const Eigen::Isometry3d poses[3] = {
      pose_of(0.3, {0.2, 1.0, 0.1}, {0.45, -0.10, 0.21}),
      pose_of(2.5, {1.0, -0.3, 0.4}, {0.47, -0.08, 0.19}),
      pose_of(-1.2, {0.1, 0.1, 1.0}, {0.50, 0.02, 0.18}),
  };
  const double times[3] = {1.25, 1.5, 1.75};
  const int W = 36, H = 28;  // smaller than the queue's largest frame
  std::vector<std::uint8_t> pixels[2];
  arm::UltrasoundFrame frames[2];
  for (int n = 0; n < 2; ++n) {
    pixels[n].resize(static_cast<std::size_t>(W) * H);
    for (int i = 0; i < W * H; ++i) pixels[n][static_cast<std::size_t>(i)] = static_cast<std::uint8_t>((i * 13 + n * 101) & 0xff);
    frames[n].t = times[n + 1] - 0.01;
    frames[n].index = static_cast<std::uint64_t>(n + 1);
    frames[n].width = W;
    frames[n].height = H;
    frames[n].pixels = pixels[n].data();
    frames[n].spacing_x_m = 0.3e-3;
    frames[n].spacing_y_m = 0.25e-3;
    // Calibration: the image's first pixel 5.4 mm to the side of the probe face, the rows going down.
    frames[n].image_to_probe = pose_of(M_PI / 2, {1.0, 0.0, 0.0}, {-0.0054, 0.0, 0.002}).matrix();
  }
  {
    test::AllocationCounter counter;  // the control cycle's side
    server.publish_pose(times[0], poses[0]);
    server.publish_pose(times[1], poses[1]);
    server.publish_frame(frames[0], poses[1]);
    server.publish_pose(times[2], poses[2]);
    server.publish_frame(frames[1], poses[2]);
    EXPECT_EQ(counter.count(), 0u);
  }
  client.join();
  server.stop();

  ASSERT_TRUE(got.connected);
  EXPECT_EQ(got.bad_crc, 0);
  EXPECT_TRUE(got.other.empty());
  ASSERT_EQ(got.transforms.size(), 3u);
  ASSERT_EQ(got.images.size(), 2u);
  for (int n = 0; n < 3; ++n) {
    const test::IgtlReceivedTransform& t = got.transforms[static_cast<std::size_t>(n)];
    EXPECT_EQ(t.name, "ProbeToReference");
    EXPECT_NEAR(t.timestamp, 1.7e9 + times[n], 1e-6);
    const Eigen::Matrix3d R = t.matrix.topLeftCorner<3, 3>();
    EXPECT_TRUE(R.isApprox(poses[n].linear(), 1e-6)) << t.matrix;
    for (int r = 0; r < 3; ++r) EXPECT_NEAR(t.matrix(r, 3), 1e3 * poses[n].translation()(r), 1e-3);  // mm
    EXPECT_TRUE((t.matrix.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1))));
  }
  for (int n = 0; n < 2; ++n) {
    const test::IgtlReceivedImage& im = got.images[static_cast<std::size_t>(n)];
    EXPECT_EQ(im.name, "Image_Reference");
    EXPECT_NEAR(im.timestamp, 1.7e9 + frames[n].t, 1e-6);
    EXPECT_EQ(im.size[0], W);
    EXPECT_EQ(im.size[1], H);
    EXPECT_EQ(im.size[2], 1);
    EXPECT_EQ(im.scalar_type, igtl::ImageMessage::TYPE_UINT8);
    EXPECT_EQ(im.components, 1);
    EXPECT_FLOAT_EQ(im.spacing[0], 0.3f);
    EXPECT_FLOAT_EQ(im.spacing[1], 0.25f);
    EXPECT_EQ(im.pixels, pixels[n]);
    // Where Slicer puts pixel (col, row): OpenIGTLink's matrix holds the unit axes and the
    // image centre, so first pixel = centre - (size - 1) / 2 * spacing along i and j.
    const Eigen::Matrix3d axes = im.matrix.topLeftCorner<3, 3>();
    EXPECT_TRUE((axes.transpose() * axes).isApprox(Eigen::Matrix3d::Identity(), 1e-6));
    const Eigen::Vector3d first = im.matrix.block<3, 1>(0, 3) - axes.col(0) * (im.spacing[0] * 0.5 * (W - 1)) -
                                  axes.col(1) * (im.spacing[1] * 0.5 * (H - 1));
    const Eigen::Matrix4d image_to_base = poses[n + 1].matrix() * frames[n].image_to_probe;
    for (const auto& [col, row] : {std::pair{0, 0}, std::pair{W - 1, 0}, std::pair{0, H - 1}, std::pair{W - 1, H - 1},
                                   std::pair{17, 9}}) {
      const Eigen::Vector3d slicer = first + axes.col(0) * (im.spacing[0] * col) + axes.col(1) * (im.spacing[1] * row);
      const Eigen::Vector4d truth_m = image_to_base * Eigen::Vector4d(col * 0.3e-3, row * 0.25e-3, 0.0, 1.0);
      EXPECT_LT((slicer - 1e3 * truth_m.head<3>()).norm(), 1e-3) << "pixel " << col << ", " << row;
    }
  }
  EXPECT_EQ(server.counters().transforms_sent.load(), 3u);
  EXPECT_EQ(server.counters().images_sent.load(), 2u);
  EXPECT_EQ(server.counters().transforms_dropped.load() + server.counters().images_dropped.load(), 0u);
}

TEST(RecordIgtlLive, LimitsThePoseRateServesEveryClientAndDropsWhatItCannotHold) {
  IgtlLiveOptions lo;
  lo.port = 0;
  lo.pose_rate_hz = 50.0;
  lo.pose_slots = 256;  // room for the whole burst below
  lo.frame_width = 16;
  lo.frame_height = 16;
  IgtlLiveServer server(lo);
  const int kExpected = 50;  // one second of 1 kHz samples at 50 Hz
  test::IgtlReceived a, b;
  auto listen = [&](test::IgtlReceived& into) {
    into = test::igtl_receive("127.0.0.1", server.port(), 20.0, 20.0, false, [&](const test::IgtlReceived& r) {
      return static_cast<int>(r.transforms.size()) >= kExpected;
    });
  };
  std::thread ta(listen, std::ref(a)), tb(listen, std::ref(b));
  ASSERT_TRUE(wait_for([&] { return server.clients() == 2; }));
  for (int i = 0; i < 1000; ++i) server.publish_pose(1e-3 * i, pose_of(0.0, {0, 0, 1}, {0.4, 0.0, 0.001 * i}));
  // A frame larger than the announced size cannot be queued: dropped and counted, never cut.
  std::vector<std::uint8_t> big(32 * 32, 7);
  arm::UltrasoundFrame f;
  f.width = f.height = 32;
  f.pixels = big.data();
  server.publish_frame(f, Eigen::Isometry3d::Identity());
  ta.join();
  tb.join();
  server.stop();
  EXPECT_EQ(server.counters().transforms_queued.load(), static_cast<std::uint64_t>(kExpected));
  EXPECT_EQ(server.counters().transforms_sent.load(), 2u * kExpected);
  EXPECT_EQ(server.counters().images_dropped.load(), 1u);
  EXPECT_EQ(server.counters().images_sent.load(), 0u);
  for (const test::IgtlReceived* r : {&a, &b}) {
    ASSERT_EQ(r->transforms.size(), static_cast<std::size_t>(kExpected));
    EXPECT_EQ(r->bad_crc, 0);
    // Every 20th sample: z = 0, 20, 40, ... mm.
    for (int n = 0; n < kExpected; ++n) EXPECT_NEAR(r->transforms[static_cast<std::size_t>(n)].matrix(2, 3), 20.0 * n, 1e-3);
  }
}

TEST(RecordIgtlLive, RefusesAnAddressItCannotListenOn) {
  IgtlLiveOptions lo;
  lo.port = 0;
  IgtlLiveServer first(lo);
  IgtlLiveOptions same = lo;
  same.port = first.port();
  try {
    IgtlLiveServer second(same);
    FAIL() << "a second server listened on the same port";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot listen on 127.0.0.1:" + std::to_string(first.port())), std::string::npos)
        << e.what();
  }
}
