#pragma once
// The Wii Remote + MotionPlus numbers used by the `wiimote` noise model, the
// driver's fallbacks and the reports: the one place they are written down.
// Sources: shared/docs/wiimote-protocol.md (kernel hid-wiimote, wiiuse,
// Dolphin, WiiBrew) and the ADXL330 / IDG-600 data sheets' typical values.

namespace posewatch::wiimote {

inline constexpr double kStandardGravity = 9.80665;  // m/s^2

// Accelerometer (ADXL330): 10-bit counts, zero g at about 0x200.
inline constexpr double kAccelCountsPerG = 104.0;       // 1 g is 100-106 counts above zero
inline constexpr double kAccelRangeG = 3.6;             // saturation, either sign
inline constexpr double kAccelOffsetErrorCounts = 3.0;  // per-axis residual zero error, uniform +-
inline constexpr double kAccelNoiseCounts = 2.0;        // white noise, standard deviation

// MotionPlus gyroscopes: 14-bit counts, zero rate near 8192.
inline constexpr double kGyroSlowCountsPerDegS = 20.0;  // wiiuse / WiiBrew
inline constexpr double kGyroFastRatio = 4.5;           // slow / fast sensitivity, all sources
inline constexpr double kGyroHalfRangeCounts = 8192.0;
inline constexpr double kGyroBiasCounts = 4.0;   // residual bias after the T-pose rest, uniform +-
inline constexpr double kGyroNoiseCounts = 2.0;  // white noise, standard deviation

// Orientation from gyro integration corrected towards gravity (1/s).
inline constexpr double kOrientationTiltGain = 1.0;

// Reports arrive at most every 10 ms.
inline constexpr double kReportRateHz = 100.0;

}  // namespace posewatch::wiimote
