#pragma once
// The surveillance on real people: every SisFall trial under the given
// folders, read with the capture node's own conversion (common/sisfall) at
// the remotes' 100 Hz, through the live SurveillanceMonitor as a belt
// remote alone. A fall trial (code F..) is detected when it raises a fall
// alert; a daily-activity trial (D..) must raise none. A file that cannot
// be read is reported as skipped, with the reason, and the rest go on.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "server/surveillance/surveillance_monitor.h"

namespace posewatch {

// The anchor the product's rule is measured against: an impact above 2 g,
// then lying (trunk tilt above 60 degrees) held for 1 s, within 2 s of it.
class TwoLineFallRule {
 public:
  // True when a fall is raised at this frame.
  bool Push(double time, const TrunkState& trunk);

 private:
  double last_impact_ = -1e9, lying_since_ = -1, last_alert_ = -1e9;
};

struct SisfallEvalOptions {
  std::vector<std::filesystem::path> folders;
  bool two_line_rule = false;  // the anchor's fall alerts instead of the product's
  AlertRuleOptions alert_rules;
  PostureOptions posture;
  double rate = 100;  // the remotes' report rate
};

struct SisfallAlert {
  std::string kind;
  double t = 0;  // seconds from the file's start
};

struct SisfallFile {
  std::string file, code, subject, group;  // group: SA (young) or SE (elderly)
  bool expected_fall = false;
  std::string skipped;  // why it was not evaluated; empty when it was
  std::vector<SisfallAlert> alerts;
  std::vector<PostureSegment> postures;
  double impact_t = 0;  // the largest acceleration
  // The first fall alert's time from impact_t (falls detected; negative when
  // it came first: the largest peak need not be the fall's).
  double alert_delay_s = -1;
  bool fall_alerted() const;
};

struct SisfallScore {
  int falls = 0, falls_detected = 0, adls = 0, adls_clean = 0;
  double sensitivity() const { return falls ? double(falls_detected) / falls : 0; }
  double specificity() const { return adls ? double(adls_clean) / adls : 0; }
  double accuracy() const {
    return falls + adls ? double(falls_detected + adls_clean) / (falls + adls) : 0;
  }
};

// How many trials of one activity code found each posture at some point.
struct PostureCounts {
  int trials = 0, upright = 0, sitting = 0, lying = 0;
};

struct SisfallReport {
  std::vector<SisfallFile> files;
  SisfallScore overall;
  std::map<std::string, SisfallScore> by_group;  // SA, SE
  std::map<std::string, int> misses_by_code, false_alarms_by_code;
  std::map<std::string, PostureCounts> postures_by_code;
  double mean_delay_s = 0, p95_delay_s = 0, max_delay_s = 0;
  int skipped = 0;
};

Result<SisfallReport> EvaluateSisfall(const SisfallEvalOptions& options);

}  // namespace posewatch
