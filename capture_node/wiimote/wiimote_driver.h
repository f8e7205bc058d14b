#pragma once
// One Wii Remote (+ MotionPlus) over a HidTransport: start-up (LEDs, status,
// EEPROM accelerometer calibration, MotionPlus calibration and activation,
// continuous reporting mode 0x35) and decoding of what it then sends. A
// status report resets the remote's reporting mode, so the driver sets it
// again after every one.

#include <string>

#include <glm/vec3.hpp>

#include "capture_node/hid/hid_transport.h"
#include "capture_node/wiimote/wiimote_protocol.h"

namespace posewatch {

struct WiimoteSample {
  int64_t time_us = 0;
  glm::dvec3 accel{0.0};  // m/s^2 in the remote's frame
  glm::dvec3 gyro{0.0};   // rad/s, x = pitch, y = roll, z = yaw
  bool gyro_valid = false;
  std::array<bool, 3> gyro_fast{};
  uint16_t buttons = 0;
  uint8_t battery = 0;
  bool battery_low = false;
};

struct WiimoteState {
  wiimote::AccelCalibration accel;
  int accel_block = -1;  // EEPROM block used: 0 at 0x0016, 1 at 0x0020
  wiimote::GyroCalibration gyro;
  bool motion_plus = false;
  uint8_t battery = 0;
  bool battery_low = false;
  int status_reports = 0;
  int malformed_reports = 0;
};

enum class PollResult { kSample, kNothing, kGone };

class WiimoteDriver {
 public:
  // LEDS: the mask shown on the remote (its body role).
  WiimoteDriver(HidTransport* transport, uint8_t leds) : transport_(transport), leds_(leds) {}

  // The start-up sequence. Errors name what did not answer.
  Status Initialize();
  // One report: kSample fills OUT; kNothing for a timeout or a report that
  // carries no sample (status, acknowledgement, a malformed report).
  Result<PollResult> Poll(int timeout_ms, WiimoteSample* out);

  const WiimoteState& state() const { return state_; }
  HidTransport* transport() const { return transport_; }

 private:
  Status Send(const std::vector<uint8_t>& report);
  // Waits for a report of type ID (others are handled and dropped).
  Result<HidReport> Expect(uint8_t id, const char* what);
  // Reads SIZE bytes of memory, in 16-byte replies; nullopt when the remote
  // reports an error (no such device at that address).
  Result<std::optional<std::vector<uint8_t>>> ReadMemory(bool registers, uint32_t address,
                                                         uint16_t size);
  Status WriteRegister(uint32_t address, uint8_t value);
  Status StartMotionPlus();
  void HandleStatus(const HidReport& r);
  bool WellFormed(const HidReport& r);

  HidTransport* transport_;
  uint8_t leds_;
  WiimoteState state_;
};

}  // namespace posewatch
