#pragma once
// An IntakeOutput that keeps everything a capture intake hands on, for its tests.

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "server/session/capture_intake.h"

namespace posewatch::testing {

// Everything an intake hands on, as it hands it on.
struct RecordedIntake : IntakeOutput {
  std::vector<TakeStart> starts;
  std::vector<std::pair<MergedFrame, bool>> frames;  // with live
  std::vector<std::pair<int64_t, std::function<void()>>> ends;
  std::vector<AlertEvent> alerts;
  int status_changes = 0;

  void StartTake(TakeStart start) override { starts.push_back(std::move(start)); }
  void PushFrame(const MergedFrame& frame, bool live) override { frames.emplace_back(frame, live); }
  void EndTake(int64_t samples, std::function<void()> written) override {
    ends.emplace_back(samples, std::move(written));
  }
  void Alert(const AlertEvent& event) override { alerts.push_back(event); }
  void StatusChanged() override { ++status_changes; }
  int Alerted(const std::string& kind) const {
    int n = 0;
    for (const AlertEvent& a : alerts) n += a.kind == kind;
    return n;
  }
};

}  // namespace posewatch::testing
