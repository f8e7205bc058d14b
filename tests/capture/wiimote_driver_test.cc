#include "capture_node/wiimote/wiimote_driver.h"

#include <gtest/gtest.h>

#include "capture_node/hid/scripted_transport.h"
#include "capture_node/wiimote/wiimote_protocol.h"
#include "common/sensors/wiimote_constants.h"

namespace posewatch {
namespace {

std::filesystem::path Fixture(const std::string& name) {
  return std::filesystem::path(POSEWATCH_TEST_FIXTURES) / "hidlog" / name;
}

ScriptedTransport Load(const std::string& name) {
  Result<ScriptedTransport> t = ScriptedTransport::Load(Fixture(name));
  EXPECT_TRUE(t.ok()) << t.error().message;
  return std::move(*t);
}

// Polls until the script ends; returns the samples.
std::vector<WiimoteSample> Drain(WiimoteDriver* driver, ScriptedTransport* t, bool* gone) {
  std::vector<WiimoteSample> out;
  WiimoteSample s;
  for (int i = 0; i < 1000; ++i) {
    Result<PollResult> r = driver->Poll(0, &s);
    EXPECT_TRUE(r.ok()) << r.error().message;
    if (!r.ok()) break;
    if (*r == PollResult::kGone) {
      *gone = true;
      break;
    }
    if (*r == PollResult::kSample) out.push_back(s);
  }
  EXPECT_TRUE(t->finished() || *gone);
  return out;
}

TEST(WiimoteProtocol, EepromTestVector) {
  const uint8_t block[10] = {0x82, 0x82, 0x82, 0x15, 0x9C, 0x9C, 0x9E, 0x38, 0x40, 0x3E};
  std::optional<wiimote::AccelCalibration> c = wiimote::ParseAccelCalibration(block);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->zero, (std::array<int, 3>{521, 521, 521}));
  EXPECT_EQ(c->one_g, (std::array<int, 3>{627, 626, 632}));
  uint8_t bad[10];
  std::copy(block, block + 10, bad);
  bad[9] ^= 1;
  EXPECT_FALSE(wiimote::ParseAccelCalibration(bad));
}

// Found by fuzz_wiimote_reports: a report too short for the accelerometer
// was read past its end.
TEST(WiimoteProtocol, ShortReportsDecodeToNothing) {
  const std::vector<uint8_t> buttons_only = {0x30, 0x00, 0x08};
  const wiimote::CoreData d = wiimote::DecodeCore(buttons_only);
  EXPECT_EQ(d.buttons, 0);
  EXPECT_EQ(d.accel, (std::array<int, 3>{0, 0, 0}));
  EXPECT_FALSE(wiimote::DecodeMotionPlus(std::span<const uint8_t>(buttons_only)));
}

TEST(WiimoteDriver, StartsUpAndDecodesSamples) {
  ScriptedTransport t = Load("startup.hidlog");
  WiimoteDriver driver(&t, 0x10);
  Status s = driver.Initialize();
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(driver.state().accel_block, 0);
  EXPECT_TRUE(driver.state().motion_plus);
  EXPECT_TRUE(driver.state().gyro.valid);
  EXPECT_DOUBLE_EQ(driver.state().gyro.slow_degrees, 270);
  EXPECT_DOUBLE_EQ(driver.state().gyro.fast_degrees, 1200);
  EXPECT_EQ(driver.state().battery, 0xC8);
  bool gone = false;
  std::vector<WiimoteSample> samples = Drain(&driver, &t, &gone);
  ASSERT_EQ(samples.size(), 10u);
  const WiimoteSample& a = samples[0];
  EXPECT_EQ(a.time_us, 80000);
  // x = 521 = zero; z = 627 arrives as 626 (its low bit is not sent).
  EXPECT_NEAR(a.accel.x, 0.0, 1e-9);
  EXPECT_NEAR(a.accel.z, 105.0 / 111.0 * wiimote::kStandardGravity, 1e-9);
  ASSERT_TRUE(a.gyro_valid);
  // Slow mode, from the calibration dump: (4 raw - zero) * 270 / (scale - zero) deg/s.
  EXPECT_NEAR(a.gyro.x, -0.23465005631997818, 1e-9);  // pitch
  EXPECT_NEAR(a.gyro.y, 0.4692202416710995, 1e-9);    // roll
  EXPECT_NEAR(a.gyro.z, -0.44543142769179, 1e-9);     // yaw
  EXPECT_EQ(a.buttons, 0);
}

TEST(WiimoteDriver, ButtonsFastModeAndAnAxisAtOneG) {
  ScriptedTransport t = Load("motion.hidlog");
  WiimoteDriver driver(&t, 0x10);
  ASSERT_TRUE(driver.Initialize().ok());
  bool gone = false;
  std::vector<WiimoteSample> samples = Drain(&driver, &t, &gone);
  ASSERT_EQ(samples.size(), 3u);
  EXPECT_EQ(samples[0].buttons, wiimote::kButtonA);
  EXPECT_NEAR(samples[0].accel.x, 111.0 / 106.0 * wiimote::kStandardGravity, 1e-9);
  EXPECT_TRUE(samples[0].gyro_fast[2]);
  EXPECT_FALSE(samples[0].gyro_fast[0]);
  EXPECT_NEAR(samples[0].gyro.z, -5.612619702226617, 1e-9);
}

TEST(WiimoteDriver, StatusReportMidStreamSetsTheModeAgain) {
  ScriptedTransport t = Load("status_midstream.hidlog");
  WiimoteDriver driver(&t, 0x10);
  ASSERT_TRUE(driver.Initialize().ok());
  bool gone = false;
  std::vector<WiimoteSample> samples = Drain(&driver, &t, &gone);
  EXPECT_EQ(samples.size(), 10u);
  EXPECT_TRUE(t.finished());  // the script's `out 12 04 35` after the status was written
  EXPECT_TRUE(driver.state().battery_low);
  EXPECT_EQ(samples.back().battery, 0x40);
}

TEST(WiimoteDriver, WrongLengthReportIsSkippedAndCounted) {
  ScriptedTransport t = Load("wrong_length.hidlog");
  WiimoteDriver driver(&t, 0x10);
  ASSERT_TRUE(driver.Initialize().ok());
  bool gone = false;
  std::vector<WiimoteSample> samples = Drain(&driver, &t, &gone);
  EXPECT_EQ(samples.size(), 6u);
  EXPECT_EQ(driver.state().malformed_reports, 1);
}

TEST(WiimoteDriver, RemoteThatDisappearsIsStartedAgainWhenItReturns) {
  ScriptedTransport t = Load("gone_and_back.hidlog");
  WiimoteDriver driver(&t, 0x10);
  ASSERT_TRUE(driver.Initialize().ok());
  bool gone = false;
  EXPECT_EQ(Drain(&driver, &t, &gone).size(), 4u);
  ASSERT_TRUE(gone);
  Result<bool> back = t.Reopen();
  ASSERT_TRUE(back.ok() && *back);
  ASSERT_TRUE(driver.Initialize().ok());
  gone = false;
  std::vector<WiimoteSample> after = Drain(&driver, &t, &gone);
  ASSERT_EQ(after.size(), 4u);
  EXPECT_EQ(after[0].time_us, 2080000);
}

TEST(WiimoteDriver, BadEepromIsAClearError) {
  ScriptedTransport t = Load("bad_eeprom.hidlog");
  WiimoteDriver driver(&t, 0x10);
  Status s = driver.Initialize();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("checksum"), std::string::npos) << s.error().message;
}

TEST(ScriptedTransport, WrongWriteNamesTheLine) {
  ScriptedTransport t = Load("startup.hidlog");
  WiimoteDriver driver(&t, 0x20);  // LED 2, the script expects LED 1
  Status s = driver.Initialize();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(
      s.error().message.find("startup.hidlog:3: the driver wrote 11 20, the script expects 11 10"),
      std::string::npos)
      << s.error().message;
}

TEST(ScriptedTransport, MalformedScriptsAreErrorsWithLineNumbers) {
  auto err = [](std::string_view text) {
    Result<ScriptedTransport> t = ScriptedTransport::Parse(text, "x.hidlog");
    return t.ok() ? std::string() : t.error().message;
  };
  EXPECT_EQ(err("0 in 20 00\nabc in 20\n"),
            "x.hidlog:2: expected a time in milliseconds (0 to a year), found 'abc'");
  // Found by fuzz_hidlog: a time whose microseconds overflow int64 (undefined).
  EXPECT_EQ(err("1e300 in 20 00\n"),
            "x.hidlog:1: expected a time in milliseconds (0 to a year), found '1e300'");
  EXPECT_EQ(err("0 sideways 20\n"), "x.hidlog:1: expected 'in', 'out' or 'gone', found 'sideways'");
  EXPECT_EQ(err("0 in 2\n"), "x.hidlog:1: expected hex bytes, found ' 2'");
  EXPECT_EQ(err("0 in zz\n"), "x.hidlog:1: 'zz' is not a hex byte");
  EXPECT_EQ(err("5 in 20\n4 in 20\n"), "x.hidlog:2: time goes backwards");
  EXPECT_EQ(err("# only a comment\n\n"), "");
}

}  // namespace
}  // namespace posewatch
