#include "server/eval/sisfall_evaluation.h"

#include <algorithm>
#include <cmath>

#include "common/sisfall/sisfall_file.h"
#include "server/database/action_labels.h"

namespace posewatch {

bool SisfallFile::fall_alerted() const {
  return std::any_of(alerts.begin(), alerts.end(),
                     [](const SisfallAlert& a) { return a.kind == "fall"; });
}

bool TwoLineFallRule::Push(double time, const TrunkState& trunk) {
  if (!trunk.valid) return false;
  if (trunk.accel_g > 2.0) last_impact_ = time;
  if (trunk.tilt_deg <= 60) {
    lying_since_ = -1;
    return false;
  }
  if (lying_since_ < 0) lying_since_ = time;
  if (time - lying_since_ < 1.0 || time - last_impact_ > 2.0 || time - last_alert_ < 10)
    return false;
  last_alert_ = time;
  return true;
}

namespace {

void Evaluate(const std::vector<SensorReading>& readings, const SisfallEvalOptions& o,
              SisfallFile* out) {
  AlertRuleOptions rules = o.alert_rules;
  PostureOptions posture = o.posture;
  rules.fall.rate = posture.rate = o.rate;
  SurveillanceMonitor monitor(rules, ActionLabels(), 2.0, posture);
  const int waist = static_cast<int>(SensorSite::kWaist);
  SensorInput in;
  in.present.set(waist);
  std::vector<AlertEvent> alerts;
  TwoLineFallRule anchor;
  double peak = -1;
  for (size_t i = 0; i < readings.size(); ++i) {
    in.time = static_cast<double>(i) / o.rate;
    in.readings[waist] = readings[i];
    alerts.clear();
    (void)monitor.PushFrame(in, 0, {}, &alerts);
    if (o.two_line_rule) {
      alerts.clear();
      if (anchor.Push(in.time, monitor.trunk())) alerts.push_back({"fall", {}, in.time, "", {}});
    }
    for (const AlertEvent& a : alerts) out->alerts.push_back({a.kind, a.time});
    const double a = glm::length(readings[i].accel);
    if (a > peak) {
      peak = a;
      out->impact_t = in.time;
    }
  }
  alerts.clear();
  if (!o.two_line_rule) monitor.Finish(&alerts);
  for (const AlertEvent& a : alerts) out->alerts.push_back({a.kind, a.time});
  monitor.posture().Finish();
  out->postures = monitor.posture().segments();
  for (const SisfallAlert& a : out->alerts) {
    if (a.kind == "fall") {
      out->alert_delay_s = a.t - out->impact_t;
      break;
    }
  }
}

}  // namespace

Result<SisfallReport> EvaluateSisfall(const SisfallEvalOptions& o) {
  SisfallReport r;
  std::vector<double> delays;
  for (const std::filesystem::path& folder : o.folders) {
    Result<std::vector<std::filesystem::path>> files = FindSisfallTrials(folder);
    if (!files) return files.error();
    for (const std::filesystem::path& path : *files) {
      SisfallFile f;
      f.file = path.string();
      Result<SisfallName> name = ParseSisfallName(path);
      Result<SisfallTrial> trial =
          name ? ReadSisfallTrial(path) : Result<SisfallTrial>(name.error());
      if (name) {
        f.code = name->code;
        f.subject = name->subject;
        f.group = name->group();
        f.expected_fall = name->fall();
      }
      const std::vector<SensorReading> readings =
          trial ? WaistReadings(*trial, o.rate) : std::vector<SensorReading>();
      if (!trial || readings.empty()) {
        f.skipped = trial ? path.string() + ": too short for one sample at " +
                                std::to_string(o.rate) + " Hz"
                          : trial.error().message;
        ++r.skipped;
        r.files.push_back(std::move(f));
        continue;
      }
      Evaluate(readings, o, &f);
      SisfallScore& g = r.by_group[f.group];
      for (SisfallScore* s : {&r.overall, &g}) {
        if (f.expected_fall) {
          ++s->falls;
          s->falls_detected += f.fall_alerted();
        } else {
          ++s->adls;
          s->adls_clean += !f.fall_alerted();
        }
      }
      PostureCounts& pc = r.postures_by_code[f.code];
      ++pc.trials;
      for (Posture p : {Posture::kUpright, Posture::kSitting, Posture::kLying}) {
        const bool found = std::any_of(f.postures.begin(), f.postures.end(),
                                       [&](const PostureSegment& s) { return s.posture == p; });
        (p == Posture::kUpright   ? pc.upright
         : p == Posture::kSitting ? pc.sitting
                                  : pc.lying) += found;
      }
      if (f.expected_fall && !f.fall_alerted()) ++r.misses_by_code[f.code];
      if (!f.expected_fall && f.fall_alerted()) ++r.false_alarms_by_code[f.code];
      if (f.expected_fall && f.fall_alerted()) delays.push_back(f.alert_delay_s);
      r.files.push_back(std::move(f));
    }
  }
  if (!delays.empty()) {
    std::sort(delays.begin(), delays.end());
    double sum = 0;
    for (double d : delays) sum += d;
    r.mean_delay_s = sum / static_cast<double>(delays.size());
    r.max_delay_s = delays.back();
    const size_t k = static_cast<size_t>(std::ceil(0.95 * static_cast<double>(delays.size()))) - 1;
    r.p95_delay_s = delays[std::min(k, delays.size() - 1)];
  }
  return r;
}

}  // namespace posewatch
