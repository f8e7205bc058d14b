#pragma once
// SisFall trials (A. Sucerquia, J. D. Lopez, J. F. Vargas-Bonilla, "SisFall:
// A Fall and Movement Dataset", Sensors 17(1):198, 2017): one device worn on
// the belt buckle, 200 Hz, a line per sample of nine integer counts ending
// in ';': ADXL345 acceleration (13 bits, +-16 g), ITG3200 angular rate
// (16 bits, +-2000 deg/s), MMA8451Q acceleration (not used here).
//
// The device stands upright on the belt with its y axis pointing down (it
// reads -1 g on y when the wearer stands), so as posewatch's `waist` remote
// its readings are turned half a turn about x into the pelvis' frame, where
// up is +y: x stays, y and z change sign. The capture node's sisfall source
// and posewatch-falls both read trials through here.

#include <filesystem>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/sensors/virtual_sensors.h"
#include "common/util/result.h"

namespace posewatch {

inline constexpr double kSisfallRate = 200.0;  // Hz

struct SisfallTrial {
  std::filesystem::path path;
  std::vector<glm::dvec3> accel;  // m/s^2, specific force, device frame
  std::vector<glm::dvec3> gyro;   // rad/s, device frame
};

// What a trial's file name says: `<CODE>_<SUBJECT>_R<NN>.txt`.
struct SisfallName {
  std::string code;     // D01-D19 (daily activities), F01-F15 (falls)
  std::string subject;  // SA01 (young adults), SE01 (elderly), ...
  int trial = 0;
  bool fall() const { return !code.empty() && code[0] == 'F'; }
  std::string group() const { return subject.substr(0, 2); }  // SA or SE
};
// An error when the name does not follow the pattern.
Result<SisfallName> ParseSisfallName(const std::filesystem::path& path);

// Reads and converts a trial. A malformed or truncated line, or a file with
// no samples, is an error naming FILE:LINE.
Result<SisfallTrial> ReadSisfallTrial(const std::filesystem::path& path);
// The same for TEXT, the contents of PATH.
Result<SisfallTrial> ParseSisfallTrial(std::string_view text, const std::filesystem::path& path);

// TRIAL at RATE (box-averaged) as the waist remote measures it, in the
// pelvis' frame, with its orientation tracked from the rates and gravity
// (the filter the simulated remotes use) starting level with the first
// sample's gravity.
std::vector<SensorReading> WaistReadings(const SisfallTrial& trial, double rate);

// The trial files under PATH: PATH itself when it is a file, else every
// .txt under it whose name parses as a trial (recursively), sorted.
Result<std::vector<std::filesystem::path>> FindSisfallTrials(const std::filesystem::path& path);

}  // namespace posewatch
