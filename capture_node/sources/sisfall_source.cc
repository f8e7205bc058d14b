#include "capture_node/sources/sisfall_source.h"

#include "capture_node/sources/pacer.h"
#include "common/sisfall/sisfall_file.h"
#include "proto/wire_convert.h"

namespace posewatch {
namespace {

class SisfallSource : public SampleSource {
 public:
  SisfallSource(std::vector<std::vector<SensorReading>> trials, double rate, bool fast)
      : trials_(std::move(trials)), rate_(rate), pacer_(fast) {}

  Result<bool> Poll(std::vector<wire::SensorSample>* out) override {
    for (int n = 0; !Done() && pacer_.Due(Offset()); Advance()) {
      if (pacer_.fast() && ++n > Pacer::kFastSlice) break;
      wire::SensorSample& s = out->emplace_back();
      s.set_site(static_cast<uint32_t>(SensorSite::kWaist));
      s.set_device_time_us(static_cast<int64_t>(emitted_ * 1e6 / rate_));
      s.set_host_time_us(pacer_.HostTime(Offset()));
      ReadingToWire(trials_[trial_][frame_], &s);
      s.set_flags(wire::SAMPLE_GYRO_VALID);
      s.set_battery(0xC8);
    }
    return !Done();
  }
  double Idle() const override { return Done() ? 0.0 : pacer_.Wait(Offset()); }
  SiteMask Sites() const override { return SiteMask().set(static_cast<int>(SensorSite::kWaist)); }

 private:
  bool Done() const { return trial_ >= trials_.size(); }
  double Offset() const { return static_cast<double>(emitted_) / rate_; }
  void Advance() {
    ++emitted_;
    if (++frame_ >= trials_[trial_].size()) {
      frame_ = 0;
      ++trial_;
    }
  }

  std::vector<std::vector<SensorReading>> trials_;
  double rate_;
  Pacer pacer_;
  size_t trial_ = 0, frame_ = 0;
  int64_t emitted_ = 0;
};

}  // namespace

Result<std::unique_ptr<SampleSource>> CreateSisfallSource(const std::filesystem::path& path,
                                                          double rate, bool fast) {
  Result<std::vector<std::filesystem::path>> files = FindSisfallTrials(path);
  if (!files) return files.error();
  std::vector<std::vector<SensorReading>> trials;
  for (const std::filesystem::path& f : *files) {
    Result<SisfallTrial> t = ReadSisfallTrial(f);
    if (!t) return t.error();
    trials.push_back(WaistReadings(*t, rate));
    if (trials.back().empty()) {
      return Error{f.string() + ": too short for one sample at " + std::to_string(rate) + " Hz"};
    }
  }
  return std::unique_ptr<SampleSource>(
      std::make_unique<SisfallSource>(std::move(trials), rate, fast));
}

}  // namespace posewatch
