// The SAI Redis protocol (lib/sai): the value reader on what SAI's writers print and on bytes
// nobody should print, the URL and password rules, the cycle histogram, and the controller's
// arm against a scripted driver on a private redis-server (lock step, so nothing depends on
// the machine's load).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <thread>

#include "core/errors.h"
#include "redis_server.h"
#include "sai/cycle_timing.h"
#include "sai/driver_link.h"
#include "sai/redis_arm.h"
#include "sai/redis_value.h"

using namespace robus;
using sai::ValueStatus;

TEST(SaiValue, ReadsBothSaiNumberStylesAndWritesRoundTrippingText) {
  double v[7];
  // The Franka driver (%g) and SaiCommon (%f).
  const std::string g = "[2.35619,-0.785398,1e-05,0,-2.35619,1.5708,0.785398]";
  ASSERT_EQ(sai::parse_vector(g.data(), g.size(), v, 7), ValueStatus::kOk);
  EXPECT_DOUBLE_EQ(v[0], 2.35619);
  EXPECT_DOUBLE_EQ(v[2], 1e-5);
  const std::string f = " [0.000000, -0.436332,-0.000000 ]\n";
  ASSERT_EQ(sai::parse_vector(f.data(), f.size(), v, 3), ValueStatus::kOk);
  EXPECT_DOUBLE_EQ(v[1], -0.436332);
  // robus writes 17 significant digits: the doubles come back bit for bit.
  const double x[3] = {0.1, -1.0 / 3.0, 6.02214076e23};
  std::string text;
  sai::format_vector(x, 3, text);
  ASSERT_EQ(sai::parse_vector(text.data(), text.size(), v, 3), ValueStatus::kOk);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(std::memcmp(&v[i], &x[i], sizeof(double)), 0) << text;
}

TEST(SaiValue, TellsNonFiniteFromMalformedAndNeverReadsPastTheValue) {
  double v[3];
  const std::string nan = "[nan,1,-inf]";
  EXPECT_EQ(sai::parse_vector(nan.data(), nan.size(), v, 3), ValueStatus::kNonFinite);
  EXPECT_TRUE(std::isnan(v[0]));
  const std::string huge = "[1e999,1,2]";  // overflows to inf: non-finite, not a number to use
  EXPECT_EQ(sai::parse_vector(huge.data(), huge.size(), v, 3), ValueStatus::kNonFinite);
  for (const std::string bad : {"", "[", "[1,2]", "[1,2,3,4]", "1,2,3", "[1,,2,3]", "[1,2,3]x", "[1 2 3]",
                                "[0x,1,2]",
                                // a number longer than any double needs (64 characters or more)
                                "[1.0000000000000000000000000000000000000000000000000000000000000000001,1,2]"})
    EXPECT_EQ(sai::parse_vector(bad.data(), bad.size(), v, 3), ValueStatus::kMalformed) << bad;
  // A value cut where a number continues in memory: the reader stops at the value's size.
  const char buf[] = "[1,2,3]4567";
  EXPECT_EQ(sai::parse_vector(buf, 6, v, 3), ValueStatus::kMalformed);
  const char buf2[] = "[1,2,34]";
  ASSERT_EQ(sai::parse_vector(buf2, 8, v, 3), ValueStatus::kOk);
  EXPECT_EQ(v[2], 34.0);
  long long c = 0;
  EXPECT_TRUE(sai::parse_counter("42", 2, c));
  EXPECT_EQ(c, 42);
  EXPECT_FALSE(sai::parse_counter("4x", 2, c));
}

TEST(SaiUrl, RefusesAPasswordOnTheCommandLineAndReadsItFromAFileOrTheEnvironment) {
  const sai::RedisEndpoint e = sai::parse_redis_url("redis://10.0.0.2:6380/opensai", "--arm");
  EXPECT_EQ(e.host, "10.0.0.2");
  EXPECT_EQ(e.port, 6380);
  EXPECT_EQ(e.prefix, "opensai");
  EXPECT_EQ(sai::parse_redis_url("redis://localhost", "--arm").prefix, "sai");
  EXPECT_THROW(sai::parse_redis_url("redis://:hunter2@localhost", "--arm"), UsageError);
  EXPECT_THROW(sai::parse_redis_url("redis://localhost:99999", "--arm"), UsageError);
  EXPECT_THROW(sai::parse_redis_url("http://localhost", "--arm"), UsageError);
  const std::string file = testing::TempDir() + "/redis-password";
  FILE* fp = std::fopen(file.c_str(), "w");
  std::fputs("s3cret\n", fp);
  std::fclose(fp);
  EXPECT_EQ(sai::redis_password(file), "s3cret");
  setenv("ROBUS_REDIS_PASSWORD", "from-env", 1);
  EXPECT_EQ(sai::redis_password(""), "from-env");
  unsetenv("ROBUS_REDIS_PASSWORD");
  EXPECT_THROW(sai::redis_password(file + ".absent"), InputError);
}

TEST(SaiTiming, HistogramQuantilesInTenMicrosecondBins) {
  sai::DurationHistogram h;
  for (int i = 0; i < 990; ++i) h.add(1.003e-3);
  for (int i = 0; i < 10; ++i) h.add(4.505e-3);
  EXPECT_NEAR(h.quantile(0.5), 1.01e-3, 1e-9);
  EXPECT_NEAR(h.quantile(0.99), 1.01e-3, 1e-9);
  EXPECT_NEAR(h.quantile(0.999), 4.51e-3, 1e-9);
  EXPECT_DOUBLE_EQ(h.max(), 4.505e-3);
  h.add(0.5);  // beyond the last bin: the overflow bin answers with the maximum
  EXPECT_DOUBLE_EQ(h.quantile(1.0), 0.5);
}

namespace {

struct ScriptedDriver;

// A scripted lock-step driver: publishes a state per step from a function of the step.
struct ScriptedDriver {
  using Script = std::function<void(int step, ScriptedDriver& d, sai::DriverSensors& s, std::string& status)>;
  ScriptedDriver(const test::RedisServer& server, const std::string& identity, Script script)
      : link(endpoint(server), sai::KeyNames{}, std::chrono::seconds(3)), script_(std::move(script)) {
    link.announce(identity);
    publish(0);
    thread = std::thread([this] {
      try {
        for (int step = 1; !stop; ++step) {
          long long counter = 0;
          if (!link.wait_step(0.2, counter)) {
            --step;
            continue;
          }
          link.read_command(command);
          commands.push_back(command.tau);
          sai::DriverSensors s = sensors(step);
          link.publish_and_release(s, counter);
        }
      } catch (const std::exception&) {
      }
    });
  }
  ~ScriptedDriver() {
    stop = true;
    thread.join();
  }
  static sai::RedisEndpoint endpoint(const test::RedisServer& server) {
    sai::RedisEndpoint e;
    e.port = server.port();
    e.prefix = server.prefix();
    return e;
  }
  sai::DriverSensors sensors(int step) {
    for (int i = 0; i < 7; ++i) q[i] = 0.1 * i + 1e-4 * step;
    force[0] = 1.0 + 1e-3 * step;  // a real sensor's noise changes its value every sample
    sai::DriverSensors s;
    s.q = q;
    s.dq = dq;
    s.tau = tau;
    s.force = force;
    s.moment = moment;
    s.state_counter = step;
    s.applied_command_counter = step;
    status = "running";
    s.status = &status;
    script_(step, *this, s, status);
    return s;
  }
  void publish(int step) {
    sai::DriverCommand ignored;
    link.exchange(sensors(step), ignored);
  }
  sai::DriverLink link;
  Script script_;
  double q[7] = {}, dq[7] = {}, tau[7] = {}, force[3] = {1, 2, 3}, moment[3] = {0.1, 0.2, 0.3};
  std::string status;
  sai::DriverCommand command;
  std::vector<arm::Vector7d> commands;
  std::atomic<bool> stop{false};
  std::thread thread;
};

sai::RedisArmOptions lockstep_options(const test::RedisServer& server) {
  sai::RedisArmOptions o;
  o.endpoint.port = server.port();
  o.endpoint.prefix = server.prefix();
  o.lockstep = true;
  o.lockstep_timeout_s = 2.0;
  o.expected_robot = "panda";
  return o;
}

const char* kPandaIdentity = R"({"driver":"scripted","robot":"panda","joints":7})";

}  // namespace

TEST(SaiRedisArm, LockStepCarriesEveryCommandAndEveryStateAtFullPrecision) {
  const test::RedisServer server;
  if (!server.available()) GTEST_SKIP() << "redis-server is not installed";
  ScriptedDriver driver(server, kPandaIdentity, [](int, ScriptedDriver&, sai::DriverSensors&, std::string&) {});
  sai::RedisArm arm(lockstep_options(server));
  EXPECT_EQ(arm.info().robot, "panda");
  EXPECT_EQ(arm.info().driver, "scripted");
  arm.start();
  for (int k = 1; k <= 50; ++k) {
    arm::Vector7d tau;
    for (int i = 0; i < 7; ++i) tau[i] = 1.0 / (k + i + 1.0);
    arm.command(tau);
    arm.wait_cycle();
    const arm::JointState js = arm.joint_state();
    EXPECT_EQ(js.t, 1e-3 * k);  // cycles x 1 ms, not a running sum
    EXPECT_DOUBLE_EQ(js.q[3], 0.3 + 1e-4 * k);
    EXPECT_TRUE(arm.wrench().valid);
    EXPECT_DOUBLE_EQ(arm.wrench().force.z(), 3.0);
  }
  arm.stop();
  ASSERT_EQ(driver.commands.size(), 50u);
  for (int k = 1; k <= 50; ++k)
    for (int i = 0; i < 7; ++i) EXPECT_EQ(driver.commands[static_cast<std::size_t>(k - 1)][i], 1.0 / (k + i + 1.0));
  EXPECT_EQ(arm.summary_json()["commands"], 50);
}

TEST(SaiRedisArm, RefusesADriverOfAnotherRobotAndStopsOnItsHoldOrAMalformedValue) {
  const test::RedisServer server;
  if (!server.available()) GTEST_SKIP() << "redis-server is not installed";
  {
    ScriptedDriver other(server, R"({"driver":"scripted","robot":"iiwa14","joints":7})",
                         [](int, ScriptedDriver&, sai::DriverSensors&, std::string&) {});
    EXPECT_THROW(sai::RedisArm arm(lockstep_options(server)), std::invalid_argument);
  }
  {
    // The driver holds the arm from step 5 on: a hold of this controller's session stops it.
    ScriptedDriver holding(server, kPandaIdentity,
                           [](int step, ScriptedDriver& d, sai::DriverSensors&, std::string& status) {
                             if (step >= 5) status = "hold:" + d.command.session + ":watchdog";
                           });
    sai::RedisArm arm(lockstep_options(server));
    arm.start();
    int cycles = 0;
    try {
      for (; cycles < 20; ++cycles) arm.wait_cycle();
    } catch (const SafetyStop& e) {
      EXPECT_NE(std::string(e.what()).find("the driver holds the arm: watchdog"), std::string::npos) << e.what();
    }
    EXPECT_EQ(cycles, 4);
    EXPECT_FALSE(arm.health().ok);
  }
  {
    // A hold of another (an earlier, vanished) controller's session is not this one's.
    ScriptedDriver earlier(server, kPandaIdentity,
                           [](int, ScriptedDriver&, sai::DriverSensors&, std::string& status) {
                             status = "hold:1234-5678:watchdog";
                           });
    sai::RedisArm arm(lockstep_options(server));
    arm.start();
    for (int k = 0; k < 10; ++k) arm.wait_cycle();
    EXPECT_TRUE(arm.health().ok);
  }
  {
    // A value that is not an array of three numbers is a protocol error (the runner: arm_failure).
    ScriptedDriver garbled(server, kPandaIdentity,
                           [](int step, ScriptedDriver& d, sai::DriverSensors& s, std::string&) {
                             if (step < 3) return;
                             s.force = nullptr;
                             d.link.link().command({"SET", d.link.keys().ft_force, "[1.0, oops]"});
                           });
    sai::RedisArm arm(lockstep_options(server));
    arm.start();
    EXPECT_THROW(for (int k = 0; k < 10; ++k) arm.wait_cycle(), sai::TransportError);
  }
  {
    ScriptedDriver broken(server, kPandaIdentity,
                          [](int step, ScriptedDriver&, sai::DriverSensors& s, std::string&) {
      if (step >= 3) s.force = nullptr;  // the F/T stops being written: its time stops advancing
    });
    sai::RedisArm arm(lockstep_options(server));
    arm.start();
    // Reported as current for the 20 ms tolerance after its last change (step 2), then its time
    // stays: the runner's stale check stops the scan 5 ms later.
    for (int k = 0; k < 15; ++k) arm.wait_cycle();
    EXPECT_NEAR(arm.wrench().t, 0.015, 1e-12);
    for (int k = 0; k < 15; ++k) arm.wait_cycle();
    EXPECT_NEAR(arm.wrench().t, 0.0215, 0.0006);
    EXPECT_NEAR(arm.joint_state().t, 0.030, 1e-12);
  }
}
