// The recording journal (crash tail handling), the calibration that turns raw readings into probe
// pose and contact force in the phantom frame, and the narration grammar.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <thread>

#include "core/errors.h"
#include "io/session.h"
#include "record/calibration.h"
#include "record/journal.h"
#include "record/journal_to_session.h"
#include "record/netft_rdt.h"
#include "test_support.h"

using namespace robus;
using namespace robus::record;

namespace {

std::string scratch(const std::string& name) { return (test::scratch_dir("record_journal") / name).string(); }

RawWrench wrench_at(double t, double fz) {
  RawWrench w;
  w.t_host = t;
  w.t_device = std::nan("");
  w.sequence = static_cast<std::uint32_t>(t * 1000);
  w.ft = {0.0, 0.0, fz, 0.0, 0.0, 0.0};
  return w;
}

}  // namespace

TEST(RecordJournal, RoundTripsEveryRecordType) {
  const auto path = scratch("round.journal");
  {
    JournalWriter j(path, {{"configuration", {{"tool", "test"}}}}, {}, true);
    for (int i = 0; i < 500; ++i) j.add(wrench_at(i * 1e-3, 0.01 * i));
    RawPose p;
    p.t_host = 0.1;
    p.t_device = 1700000000.25;
    p.valid = true;
    p.position = {10.0, 20.0, 30.0};
    j.add(p);
    RawImage img;
    img.t_host = 0.2;
    img.width = 64;
    img.height = 48;
    img.pixels.resize(64 * 48);
    for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<std::uint8_t>(i * 7);
    j.add(img);
    j.annotation(0.3, "liver sagittal: right lobe");
    j.event(0.4, "ft", "silence", "quiet");
    j.stats({{"ok", true}});
  }
  const auto c = read_journal(path);
  EXPECT_EQ(c.tail_problem, "");
  ASSERT_EQ(c.wrenches.size(), 500u);
  EXPECT_DOUBLE_EQ(c.wrenches[321].ft[2], 3.21);
  EXPECT_EQ(c.wrenches[321].sequence, 321u);
  ASSERT_EQ(c.poses.size(), 1u);
  EXPECT_DOUBLE_EQ(c.poses[0].t_device, 1700000000.25);
  ASSERT_EQ(c.images.size(), 1u);
  EXPECT_EQ(c.images[0].pixels[1000], static_cast<std::uint8_t>(7000 & 0xff));
  ASSERT_EQ(c.annotations.size(), 1u);
  EXPECT_EQ(c.annotations[0].text, "liver sagittal: right lobe");
  ASSERT_EQ(c.events.size(), 1u);
  EXPECT_EQ(c.events[0]["kind"], "silence");
  EXPECT_TRUE(c.stats["ok"].get<bool>());
}

TEST(RecordJournal, DataReachesTheFileWithinTheFlushInterval) {
  const auto path = scratch("flush.journal");
  JournalWriter j(path, {}, {}, true);
  for (int i = 0; i < 100; ++i) j.add(wrench_at(i * 1e-3, 1.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  // Without close(): what a SIGKILL would leave.
  const auto c = read_journal(path);
  EXPECT_EQ(c.wrenches.size(), 100u);
  EXPECT_TRUE(c.stats.is_null());
}

TEST(RecordJournal, TruncatedOrCorruptTailKeepsEveryCompleteRecord) {
  const auto path = scratch("tail.journal");
  {
    JournalWriter j(path, {}, {}, true);
    for (int i = 0; i < 200; ++i) j.add(wrench_at(i * 1e-3, 2.0));
  }
  const auto full = std::filesystem::file_size(path);
  // Cut the last record in half.
  std::filesystem::resize_file(path, full - 30);
  auto c = read_journal(path);
  EXPECT_EQ(c.wrenches.size(), 199u);
  EXPECT_NE(c.tail_problem.find("truncated"), std::string::npos);
  // Flip a byte inside record 150's payload: reading stops there with a CRC message.
  std::string bytes = test::read_file(path);
  const std::size_t record = 12 + 72;  // type, length, 72-byte payload, CRC
  std::uint32_t header_payload = 0;
  std::memcpy(&header_payload, bytes.data() + 12, 4);
  const std::size_t first = 8 + 12 + header_payload;  // the first wrench record
  bytes[first + 150 * record + 20] ^= 0x40;
  test::write_file(test::scratch_dir("record_journal"), "corrupt.journal", bytes);
  c = read_journal(scratch("corrupt.journal"));
  EXPECT_EQ(c.wrenches.size(), 150u);
  EXPECT_NE(c.tail_problem.find("CRC"), std::string::npos);
}

TEST(RecordJournal, RefusesFilesThatAreNotJournals) {
  test::write_file(test::scratch_dir("record_journal"), "text.journal", "hello, not a journal at all");
  EXPECT_THROW(read_journal(scratch("text.journal")), InputError);
  EXPECT_THROW(read_journal(scratch("absent.journal")), InputError);
  // An existing journal is not overwritten without force.
  const auto path = scratch("exists.journal");
  { JournalWriter j(path, {}, {}, true); }
  EXPECT_THROW(JournalWriter(path, {}, {}, false), UsageError);
}

TEST(RecordCalibration, RawReadingsBecomeProbePoseAndTissueForceInThePhantomFrame) {
  Calibration cal;
  // Marker 10 cm along the probe's -z, turned 90 degrees about z (any rigid transform will do).
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  m.translation() = Eigen::Vector3d(0, 0, -0.10);
  cal.marker_to_probe = m;
  Eigen::Isometry3d s = Eigen::Isometry3d::Identity();
  s.translation() = Eigen::Vector3d(0, 0, -0.08);  // sensor 8 cm along -z from the face, axes aligned
  cal.sensor_to_probe = s;
  Eigen::Isometry3d tr = Eigen::Isometry3d::Identity();
  tr.translation() = Eigen::Vector3d(1.0, 0.0, 0.0);
  cal.tracker_to_phantom = tr;

  // The probe in the phantom: face centre at (0.1, 0.2, 0.3), pointing down (-y), i.e. its z
  // axis along -y: rotation of +90 degrees about x.
  Eigen::Isometry3d T_phantom_probe = Eigen::Isometry3d::Identity();
  T_phantom_probe.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T_phantom_probe.translation() = Eigen::Vector3d(0.1, 0.2, 0.3);
  const Eigen::Isometry3d T_tracker_marker = tr.inverse() * T_phantom_probe * m;

  const auto journal = scratch("calibration.journal");
  {
    JournalWriter j(journal, {{"calibration", cal.to_json()}, {"ft_force_sign", -1.0}}, {}, true);
    RawPose p;
    p.t_host = 0.0;
    p.valid = true;
    const Eigen::Quaterniond q(T_tracker_marker.linear());
    p.orientation = {q.w(), q.x(), q.y(), q.z()};
    for (int k = 0; k < 3; ++k) p.position[k] = T_tracker_marker.translation()[k] * 1000.0;  // mm
    j.add(p);
    // A force of 10 N along probe +z and 0.5 N along probe x on the tissue, applied at the face:
    // the sensor feels the reaction, and the sideways part as a moment about its own origin.
    // Journaled before the later pose it is interpolated towards, as sources interleave.
    RawWrench w;
    w.t_host = 0.5;
    w.t_device = std::nan("");
    w.ft = {-0.5, 0.0, -10.0, 0.0, -0.5 * 0.08, 0.0};
    j.add(w);
    p.t_host = 1.0;
    j.add(p);
  }
  const auto path = scratch("calibration.h5");
  convert_journal(journal, path, true);
  const io::Session session = io::read_session(path);
  ASSERT_TRUE(session.probe_pose && session.wrench);
  EXPECT_EQ(session.wrench->frame, "phantom");
  EXPECT_NEAR((session.probe_pose->position[0] - T_phantom_probe.translation()).norm(), 0.0, 1e-9);
  EXPECT_NEAR(session.probe_pose->orientation[0].angularDistance(Eigen::Quaterniond(T_phantom_probe.linear())), 0.0, 1e-9);
  // 10 N along probe z = phantom -y; 0.5 N along probe x = phantom x.
  EXPECT_NEAR((session.wrench->force[0] - Eigen::Vector3d(0.5, -10.0, 0.0)).norm(), 0.0, 1e-9);
  // The sideways force acts at the face: no moment about the face centre is left.
  EXPECT_NEAR(session.wrench->torque[0].norm(), 0.0, 1e-9);
  EXPECT_TRUE(std::isnan(session.wrench->t_device[0]));
}

TEST(RecordCalibration, RefusesANonRigidTransform) {
  nlohmann::json doc = {{"marker_to_probe", {2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}}};
  EXPECT_THROW(calibration_from_json(doc, "cal.json"), InputError);
  doc = {{"marker_to_probe", {1, 0, 0}}};
  EXPECT_THROW(calibration_from_json(doc, "cal.json"), InputError);
  doc = {{"sensor_to_probe", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}}, {"ft", {{"counts_per_force", 1000}}}};
  EXPECT_DOUBLE_EQ(calibration_from_json(doc, "cal.json").counts_per_force, 1000.0);
}

TEST(RecordNarration, LinesBecomeLabelledRanges) {
  std::vector<JournalContents::Note> lines = {{1.0, "liver sagittal: right lobe"}, {5.0, "lesion seen"},
                                              {9.0, "end"},  {12.0, "gallbladder transverse: fundus"},
                                              {20.0, "aorta: top"}};
  const auto a = narration_to_annotations(lines, 30.0);
  ASSERT_EQ(a.size(), 4u);
  EXPECT_EQ(a[0].organ, "liver");
  EXPECT_EQ(a[0].plane, "sagittal");
  EXPECT_DOUBLE_EQ(a[0].t_end, 9.0);
  EXPECT_EQ(a[1].text, "lesion seen");  // a point note inside the range
  EXPECT_DOUBLE_EQ(a[1].t_end, a[1].t_start);
  EXPECT_EQ(a[2].organ, "gallbladder");
  EXPECT_DOUBLE_EQ(a[2].t_end, 20.0);  // closed by the next range
  EXPECT_EQ(a[3].plane, "");
  EXPECT_DOUBLE_EQ(a[3].t_end, 30.0);  // closed by the end of the recording
}

TEST(RecordRdt, EncodesAndDecodesTheWireFormat) {
  const auto req = rdt_request(kRdtStartRealtime, 0);
  EXPECT_EQ(req[0], 0x12);
  EXPECT_EQ(req[1], 0x34);
  EXPECT_EQ(req[3], 0x02);
  auto parsed = parse_rdt_request(req.data(), req.size());
  ASSERT_TRUE(parsed);
  EXPECT_EQ(parsed->first, kRdtStartRealtime);
  const std::uint8_t bad[8] = {0x43, 0x21, 0, 2, 0, 0, 0, 0};
  EXPECT_FALSE(parse_rdt_request(bad, 8));
  EXPECT_FALSE(parse_rdt_request(req.data(), 7));
  RdtRecord r;
  r.rdt_sequence = 0x01020304;
  r.ft_sequence = 77;
  r.status = 0x80000000u;
  r.counts = {-1, 2, -3000000, 4, 5, -6};
  const auto bytes = encode_rdt_record(r);
  EXPECT_EQ(bytes[0], 0x01);
  EXPECT_EQ(bytes[3], 0x04);
  const auto back = decode_rdt_record(bytes.data());
  EXPECT_EQ(back.rdt_sequence, r.rdt_sequence);
  EXPECT_EQ(back.status, r.status);
  EXPECT_EQ(back.counts, r.counts);
  EXPECT_EQ(parse_netft_url("netft://192.168.1.1").port, kRdtPort);
  EXPECT_EQ(parse_netft_url("netft://sensor:5000").port, 5000);
  EXPECT_THROW(parse_netft_url("udp://sensor"), UsageError);
}

TEST(RecordSession, DeviceTimestampsAndSequenceSurviveTheSessionFile) {
  io::Session s;
  s.wrench = io::WrenchStream{};
  s.probe_pose = io::PoseStream{};
  for (int i = 0; i < 10; ++i) {
    s.wrench->t.push_back(i * 1e-3);
    s.wrench->force.push_back({0, 0, 1.0 * i});
    s.wrench->torque.push_back(Eigen::Vector3d::Zero());
    s.wrench->t_device.push_back(i == 3 ? std::nan("") : 1.7e9 + i);
    s.wrench->sequence.push_back(100 + i);
    s.probe_pose->t.push_back(i * 0.01);
    s.probe_pose->position.push_back({0.1, 0.0, 0.0});
    s.probe_pose->orientation.push_back(Eigen::Quaterniond::Identity());
    s.probe_pose->status.push_back(1);
  }
  const auto path = scratch("tdevice.h5");
  io::write_session(path, s, true);
  const auto back = io::read_session(path);
  ASSERT_EQ(back.wrench->t_device.size(), 10u);
  EXPECT_TRUE(std::isnan(back.wrench->t_device[3]));
  EXPECT_DOUBLE_EQ(back.wrench->t_device[4], 1.7e9 + 4);
  EXPECT_EQ(back.wrench->sequence[9], 109u);
  EXPECT_TRUE(back.probe_pose->t_device.empty());  // optional: absent stays absent
}
