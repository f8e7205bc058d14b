#include "capture_node/sources/replay_source.h"

#include "capture_node/sources/pacer.h"
#include "proto/sample_log.h"

namespace posewatch {
namespace {

class ReplaySource : public SampleSource {
 public:
  ReplaySource(std::vector<wire::SensorSample> samples, bool fast)
      : samples_(std::move(samples)), pacer_(fast) {
    if (!samples_.empty()) first_ = samples_.front().host_time_us();
    for (const wire::SensorSample& s : samples_) sites_.set(s.site());
  }

  Result<bool> Poll(std::vector<wire::SensorSample>* out) override {
    for (int n = 0; next_ < samples_.size() && pacer_.Due(Offset(next_)); ++next_) {
      if (pacer_.fast() && ++n > Pacer::kFastSlice * 5) break;
      wire::SensorSample& s = out->emplace_back(samples_[next_]);
      s.set_host_time_us(pacer_.HostTime(Offset(next_)));
      s.clear_sequence();
    }
    return next_ < samples_.size();
  }
  double Idle() const override {
    return next_ < samples_.size() ? pacer_.Wait(Offset(next_)) : 0.0;
  }
  SiteMask Sites() const override { return sites_; }

 private:
  double Offset(size_t i) const { return (samples_[i].host_time_us() - first_) * 1e-6; }
  std::vector<wire::SensorSample> samples_;
  Pacer pacer_;
  size_t next_ = 0;
  int64_t first_ = 0;
  SiteMask sites_;  // validated: in range
};

}  // namespace

Result<std::unique_ptr<SampleSource>> CreateReplaySource(const std::filesystem::path& log,
                                                         bool fast) {
  Result<SampleLog> read = ReadSampleLog(log);
  if (!read) return read.error();
  std::vector<wire::SensorSample> samples;
  for (const wire::SampleBatch& b : read->batches) {
    for (const wire::SensorSample& s : b.samples()) {
      if (Status v = ValidateSample(s); !v) {
        return Error{log.string() + ": " + v.error().message};
      }
      samples.push_back(s);
    }
  }
  if (samples.empty()) return Error{log.string() + ": the log holds no samples"};
  return std::unique_ptr<SampleSource>(std::make_unique<ReplaySource>(std::move(samples), fast));
}

}  // namespace posewatch
