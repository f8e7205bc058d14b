#include "server/surveillance/alert_rules.h"

#include <ctime>

#include <glm/gtc/constants.hpp>

#include "common/sensors/wiimote_constants.h"

namespace posewatch {

std::string_view SeverityName(AlertSeverity s) {
  switch (s) {
    case AlertSeverity::kInfo:
      return "info";
    case AlertSeverity::kWarning:
      return "warning";
    case AlertSeverity::kCritical:
      return "critical";
  }
  return "?";
}

double TiltDegrees(const glm::dquat& q, const glm::dvec3& axis, const glm::dvec3& up) {
  const double c = glm::clamp(glm::dot(q * axis, up), -1.0, 1.0);
  return std::acos(c) * 180.0 / glm::pi<double>();
}

bool AlertRules::InRestWindow(int64_t wall_time_us) const {
  if (wall_time_us <= 0) return false;
  const std::time_t t = static_cast<std::time_t>(wall_time_us / 1000000);
  std::tm local{};
  localtime_r(&t, &local);
  const int h = local.tm_hour;
  const int a = options_.rest_start_hour, b = options_.rest_end_hour;
  return a <= b ? (h >= a && h < b) : (h >= a || h < b);
}

void AlertRules::Fall(const RuleInput& in, double tilt, double accel_g,
                      std::vector<AlertEvent>* out) {
  if (tilt < options_.upright_deg) {
    last_upright_ = in.time;
    horizontal_since_.reset();
    fall_reported_ = false;
    for (int k = 0; k < 2; ++k) {
      const glm::dvec3& a =
          (*in.readings)[static_cast<int>(k ? SensorSite::kRightAnkle : SensorSite::kLeftAnkle)]
              .accel;
      if (glm::length(a) > 1e-6)
        standing_gravity_[k] += 0.02 * (glm::normalize(a) - standing_gravity_[k]);
    }
  }
  if (accel_g > options_.impact_g) impacts_.push_back({in.time, accel_g});
  while (!impacts_.empty() && in.time - impacts_.front().time > options_.fall_seconds + 2) {
    impacts_.pop_front();
  }
  if (tilt > options_.horizontal_deg) {
    if (!horizontal_since_) {
      // Reaching horizontal counts only when it happened fast.
      if (in.time - last_upright_ > options_.fall_seconds) return;
      horizontal_since_ = in.time;
      fall_onset_ = last_upright_;
      lying_gyro_sum_ = glm::dvec3(0.0);
      ankle_accel_sum_ = {};
      lying_frames_ = 0;
    }
    // Stillness over the end of the confirmation window (after the impact).
    if (in.time - *horizontal_since_ >= options_.lying_confirm / 2) {
      lying_gyro_sum_ += glm::abs((*in.readings)[static_cast<int>(SensorSite::kChest)].gyro);
      ankle_accel_sum_[0] += (*in.readings)[static_cast<int>(SensorSite::kLeftAnkle)].accel;
      ankle_accel_sum_[1] += (*in.readings)[static_cast<int>(SensorSite::kRightAnkle)].accel;
      ++lying_frames_;
    }
  } else {
    if (tilt < options_.horizontal_deg - 10) horizontal_since_.reset();
    return;
  }
  if (fall_reported_ || in.time - *horizontal_since_ < options_.lying_confirm) return;
  double peak = 0, peak_time = 0;
  for (const Peak& p : impacts_) {
    if (p.time >= fall_onset_ && p.time <= *horizontal_since_ + options_.impact_window &&
        p.g > peak) {
      peak = p.g;
      peak_time = p.time;
    }
  }
  if (peak == 0) return;  // lay down without an impact: not a fall
  // Lying, not bending over or tumbling on: the trunk nearly still and the legs down.
  const double trunk_rotation = glm::length(lying_gyro_sum_ / double(std::max(lying_frames_, 1)));
  // Still, an accelerometer reads gravity: how far it turned from where it
  // pointed while standing is how far the leg tilted. The more tilted leg
  // counts (one may have been mid-stride when the fall began); without
  // ankle remotes the check is left out.
  double shank = -1;
  for (int k = 0; k < 2; ++k) {
    const int a = static_cast<int>(k ? SensorSite::kRightAnkle : SensorSite::kLeftAnkle);
    const double n = glm::length(ankle_accel_sum_[k]), r = glm::length(standing_gravity_[k]);
    if (!in.present[a] || n < 1e-9 || r < 0.5) continue;
    const double c =
        glm::clamp(glm::dot(ankle_accel_sum_[k] / n, standing_gravity_[k] / r), -1.0, 1.0);
    shank = std::max(shank, std::acos(c) * 180.0 / glm::pi<double>());
  }
  if (trunk_rotation > options_.lying_max_gyro ||
      (shank >= 0 && shank < options_.lying_shank_deg)) {
    fall_reported_ = true;  // this episode is not a fall; wait for the next upright
    return;
  }
  fall_reported_ = true;
  AlertEvent e;
  e.kind = "fall";
  e.severity = AlertSeverity::kCritical;
  e.time = in.time;
  const bool confirmed = in.root_height >= 0 && in.root_height < options_.fallen_root_height;
  e.message = "impact of " + std::to_string(peak).substr(0, 4) + " g and the trunk at " +
              std::to_string(static_cast<int>(tilt)) + " degrees within " +
              std::to_string(*horizontal_since_ - fall_onset_).substr(0, 4) + " s" +
              (in.root_height < 0 ? ""
               : confirmed        ? "; the reconstruction shows the body on the floor"
                                  : "; the reconstruction does not show the body on the floor");
  e.evidence = {{"impact_g", peak},
                {"impact_t", peak_time},
                {"tilt_deg", tilt},
                {"upright_to_horizontal_s", *horizontal_since_ - fall_onset_},
                {"root_height_m", in.root_height},
                {"trunk_rotation_rad_s", trunk_rotation},
                {"shank_tilt_deg", shank},
                {"confirmed_by_pose", confirmed ? 1.0 : 0.0}};
  out->push_back(std::move(e));
}

void AlertRules::Push(const RuleInput& in, std::vector<AlertEvent>* out) {
  const int chest = static_cast<int>(SensorSite::kChest);
  const bool have_chest = in.readings && in.present[chest];
  double tilt = -1;
  if (have_chest) {
    const SensorReading& r = (*in.readings)[chest];
    if (first_time_ < 0) first_time_ = in.time;
    if (!trunk_axis_) {
      trunk_axis_sum_ += glm::inverse(r.orientation) * up_;
      if (in.time - first_time_ >= options_.reference_seconds) {
        trunk_axis_ = glm::normalize(trunk_axis_sum_);
      }
    }
    if (trunk_axis_) {
      tilt = TiltDegrees(r.orientation, *trunk_axis_, up_);
      Fall(in, tilt, glm::length(r.accel) / wiimote::kStandardGravity, out);
    }
  }

  // Lying: the trunk horizontal, or the reconstruction says so.
  const bool lying = tilt > options_.horizontal_deg || in.label == "lie";
  if (lying) {
    if (lying_since_ < 0) lying_since_ = in.time;
    if (!long_lying_reported_ && in.time - lying_since_ > options_.long_lying_seconds &&
        !InRestWindow(in.wall_time_us)) {
      long_lying_reported_ = true;
      out->push_back({"long_lying",
                      AlertSeverity::kWarning,
                      in.time,
                      "lying for " + std::to_string(static_cast<int>(in.time - lying_since_) / 60) +
                          " min outside the rest window",
                      {{"lying_s", in.time - lying_since_}, {"tilt_deg", tilt}}});
    }
  } else {
    lying_since_ = -1;
    long_lying_reported_ = false;
  }

  // No motion on any remote, while not lying or sitting.
  bool still = in.readings && in.present.any();
  for (int s = 0; still && s < kSensorSiteCount; ++s) {
    if (!in.present[s]) continue;
    const SensorReading& r = (*in.readings)[s];
    still = glm::length(r.gyro) < options_.still_gyro &&
            std::abs(glm::length(r.accel) - wiimote::kStandardGravity) < options_.still_accel;
  }
  if (still && !lying && in.label != "sit") {
    if (still_since_ < 0) still_since_ = in.time;
    if (!inactivity_reported_ && in.time - still_since_ > options_.inactivity_seconds) {
      inactivity_reported_ = true;
      out->push_back({"inactivity",
                      AlertSeverity::kWarning,
                      in.time,
                      "no motion for " +
                          std::to_string(static_cast<int>(in.time - still_since_) / 60) +
                          " min while not lying or sitting",
                      {{"still_s", in.time - still_since_}}});
    }
  } else {
    still_since_ = -1;
    inactivity_reported_ = false;
  }

  for (int s = 0; s < kSensorSiteCount; ++s) {
    if (in.battery_low[s] && !battery_reported_[s]) {
      battery_reported_.set(s);
      out->push_back(
          {"battery_low",
           AlertSeverity::kWarning,
           in.time,
           "the " + std::string(SiteName(static_cast<SensorSite>(s))) + " remote's battery is low",
           {{"site", static_cast<double>(s)}}});
    }
  }
}

}  // namespace posewatch
