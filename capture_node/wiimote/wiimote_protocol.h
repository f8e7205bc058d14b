#pragma once
// Wii Remote report layouts and decoding (shared/docs/wiimote-protocol.md):
// pure functions over report bytes, so they are tested byte by byte.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

namespace posewatch::wiimote {

inline constexpr uint16_t kVendorId = 0x057E;
inline constexpr uint16_t kProductOriginal = 0x0306;  // RVL-CNT-01
inline constexpr uint16_t kProductTr = 0x0330;        // RVL-CNT-01-TR, MotionPlus inside

enum Report : uint8_t {
  kLeds = 0x11,
  kReportingMode = 0x12,
  kStatusRequest = 0x15,
  kWriteMemory = 0x16,
  kReadMemory = 0x17,
  kStatus = 0x20,
  kReadReply = 0x21,
  kAcknowledge = 0x22,
  kButtons = 0x30,
  kButtonsAccel = 0x31,
  kButtonsAccelExt16 = 0x35,
  kButtonsAccelIrExt6 = 0x37,
};

// Size of an input report, id included; 0 for ids the driver does not know.
int InputReportSize(uint8_t id);

// Buttons (byte0 << 8 | byte1 of the payload).
inline constexpr uint16_t kButtonA = 0x0008;
inline constexpr uint16_t kButtonB = 0x0004;
inline constexpr uint16_t kButtonHome = 0x0080;

struct AccelCalibration {
  std::array<int, 3> zero{512, 512, 512};
  std::array<int, 3> one_g{616, 616, 616};
};
// A 10-byte EEPROM block; nullopt when its checksum fails.
std::optional<AccelCalibration> ParseAccelCalibration(std::span<const uint8_t> block);

struct GyroAxisCalibration {
  int zero = 8192 << 2;  // 16-bit units, as the block stores them
  int scale = 0;         // reading at `degrees` deg/s
};
struct GyroCalibration {
  // Axes in accelerometer order: x = pitch, y = roll, z = yaw.
  std::array<GyroAxisCalibration, 3> fast, slow;
  double fast_degrees = 0, slow_degrees = 0;
  bool valid = false;
};
// The 32 bytes at 0xA60020: fast block, then slow block (zero yaw, roll,
// pitch; scale yaw, roll, pitch, big-endian u16; degrees / 6; id; crc).
GyroCalibration ParseGyroCalibration(std::span<const uint8_t> bytes);

struct CoreData {
  uint16_t buttons = 0;
  std::array<int, 3> accel{};  // 10-bit counts
};
// 0x31, 0x35, 0x37; a report shorter than 6 bytes decodes to zeros.
CoreData DecodeCore(std::span<const uint8_t> report);

struct MotionPlusData {
  std::array<int, 3> rate{};  // 14-bit counts: x = pitch, y = roll, z = yaw
  std::array<bool, 3> slow{};
  bool extension_connected = false;
};
// The 6 MotionPlus bytes; nullopt for a pass-through extension frame.
std::optional<MotionPlusData> DecodeMotionPlus(std::span<const uint8_t> ext);

glm::dvec3 CalibratedAccel(const std::array<int, 3>& counts, const AccelCalibration& c);  // m/s^2
// rad/s; without a valid calibration block, the documented nominal scale.
glm::dvec3 CalibratedGyro(const MotionPlusData& d, const GyroCalibration& c);

// Output reports (rumble bit kept off).
std::vector<uint8_t> LedsReport(uint8_t leds);
std::vector<uint8_t> ModeReport(uint8_t mode);
std::vector<uint8_t> StatusRequestReport();
std::vector<uint8_t> ReadReport(bool registers, uint32_t address, uint16_t size);
std::vector<uint8_t> WriteReport(bool registers, uint32_t address, std::span<const uint8_t> data);

}  // namespace posewatch::wiimote
