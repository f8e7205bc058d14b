#include "common/sisfall/sisfall_file.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include <glm/gtc/constants.hpp>

#include "common/sensors/orientation_filter.h"
#include "common/sensors/wiimote_constants.h"
#include "common/util/file_io.h"

namespace posewatch {
namespace {

// value = (2 * range / 2^bits) * raw (the authors' Readme).
constexpr double kAccelPerCount = 2.0 * 16.0 / 8192.0 * wiimote::kStandardGravity;    // m/s^2
constexpr double kGyroPerCount = 2.0 * 2000.0 / 65536.0 * glm::pi<double>() / 180.0;  // rad/s

bool Blank(std::string_view s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return c == ' ' || c == '\t' || c == '\r'; });
}

// The device's frame to the pelvis': half a turn about x.
glm::dvec3 ToPelvis(const glm::dvec3& v) {
  return {v.x, -v.y, -v.z};
}

}  // namespace

Result<SisfallName> ParseSisfallName(const std::filesystem::path& path) {
  const std::string stem = path.stem().string();
  const auto bad = [&] {
    return Error{path.string() + ": not a SisFall trial name (CODE_SUBJECT_RNN.txt, e.g. " +
                 "F01_SA01_R01.txt)"};
  };
  if (path.extension() != ".txt") return bad();
  const size_t a = stem.find('_'), b = stem.find('_', a == std::string::npos ? a : a + 1);
  if (a != 3 || b == std::string::npos || b + 2 > stem.size() || stem[b + 1] != 'R') return bad();
  SisfallName n;
  n.code = stem.substr(0, a);
  n.subject = stem.substr(a + 1, b - a - 1);
  if ((n.code[0] != 'D' && n.code[0] != 'F') || n.subject.size() < 3 ||
      (n.subject.rfind("SA", 0) != 0 && n.subject.rfind("SE", 0) != 0)) {
    return bad();
  }
  const std::string_view digits = std::string_view(stem).substr(b + 2);
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), n.trial);
  if (ec != std::errc() || end != digits.data() + digits.size()) return bad();
  return n;
}

Result<SisfallTrial> ReadSisfallTrial(const std::filesystem::path& path) {
  Result<std::string> text = ReadFile(path);
  if (!text) return text.error();
  return ParseSisfallTrial(*text, path);
}

Result<SisfallTrial> ParseSisfallTrial(std::string_view text, const std::filesystem::path& path) {
  SisfallTrial t;
  t.path = path;
  std::string_view rest = text;
  for (int line = 1; !rest.empty(); ++line) {
    const size_t eol = rest.find('\n');
    std::string_view s = rest.substr(0, eol);
    rest = eol == std::string_view::npos ? std::string_view() : rest.substr(eol + 1);
    if (Blank(s)) continue;
    const auto where = [&](const std::string& what) {
      return Error{path.string() + ":" + std::to_string(line) + ": " + what};
    };
    const size_t semicolon = s.find(';');
    if (semicolon == std::string_view::npos || !Blank(s.substr(semicolon + 1))) {
      return where("a sample line ends in ';' (is the file truncated?)");
    }
    s = s.substr(0, semicolon);
    int values[9];
    int n = 0;
    for (;;) {
      const size_t comma = s.find(',');
      std::string_view field = s.substr(0, comma);
      while (!field.empty() && field.front() == ' ') field.remove_prefix(1);
      while (!field.empty() && field.back() == ' ') field.remove_suffix(1);
      if (n == 9) return where("more than 9 values");
      int v = 0;
      const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
      if (field.empty() || ec != std::errc() || end != field.data() + field.size()) {
        return where("value " + std::to_string(n + 1) + " ('" + std::string(field) +
                     "') is not an integer");
      }
      values[n++] = v;
      if (comma == std::string_view::npos) break;
      s = s.substr(comma + 1);
    }
    if (n != 9) return where("expected 9 values, found " + std::to_string(n));
    t.accel.emplace_back(values[0] * kAccelPerCount, values[1] * kAccelPerCount,
                         values[2] * kAccelPerCount);
    t.gyro.emplace_back(values[3] * kGyroPerCount, values[4] * kGyroPerCount,
                        values[5] * kGyroPerCount);
  }
  if (t.accel.empty()) return Error{path.string() + ":1: no samples"};
  return t;
}

std::vector<SensorReading> WaistReadings(const SisfallTrial& trial, double rate) {
  std::vector<SensorReading> out;
  if (trial.accel.empty() || trial.gyro.size() != trial.accel.size()) return out;
  const glm::dvec3 up(0, 1, 0);
  OrientationFilter filter(wiimote::kOrientationTiltGain, up);
  const glm::dvec3 first = ToPelvis(trial.accel.front());
  filter.Reset(glm::length(first) > 1e-9 ? glm::dquat(glm::normalize(first), up)
                                         : glm::dquat(1, 0, 0, 0));
  const double period = 1.0 / rate, dt = 1.0 / kSisfallRate;
  glm::dvec3 accel(0.0), gyro(0.0);
  int count = 0;
  long long ticks = 1;
  for (size_t i = 0; i < trial.accel.size(); ++i) {
    const glm::dvec3 a = ToPelvis(trial.accel[i]), w = ToPelvis(trial.gyro[i]);
    filter.Update(w, a, dt);
    accel += a;
    gyro += w;
    ++count;
    // An output sample per period, averaging what arrived within it.
    if ((static_cast<double>(i) + 1) * dt >= static_cast<double>(ticks) * period - 1e-9) {
      out.push_back({accel / double(count), gyro / double(count), filter.orientation()});
      accel = gyro = glm::dvec3(0.0);
      count = 0;
      ++ticks;
    }
  }
  return out;
}

Result<std::vector<std::filesystem::path>> FindSisfallTrials(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_regular_file(path, ec)) return std::vector{path};
  if (!std::filesystem::is_directory(path, ec)) {
    return Error{path.string() + ": no such file or folder"};
  }
  std::vector<std::filesystem::path> out;
  std::filesystem::recursive_directory_iterator it(path, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file() && ParseSisfallName(it->path())) out.push_back(it->path());
  }
  if (ec) return Error{path.string() + ": " + ec.message()};
  std::sort(out.begin(), out.end());
  if (out.empty()) return Error{path.string() + ": no SisFall trials (CODE_SUBJECT_RNN.txt)"};
  return out;
}

}  // namespace posewatch
