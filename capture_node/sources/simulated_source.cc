#include "capture_node/sources/simulated_source.h"

#include "capture_node/sources/pacer.h"
#include "common/motion/prepared_take.h"
#include "proto/wire_convert.h"

namespace posewatch {
namespace {

class SimulatedSource : public SampleSource {
 public:
  SimulatedSource(SensorTrack track, std::vector<SensorSite> sites, bool fast)
      : track_(std::move(track)), sites_(std::move(sites)), pacer_(fast) {}

  Result<bool> Poll(std::vector<wire::SensorSample>* out) override {
    for (int n = 0; next_ < track_.frame_count && pacer_.Due(Offset(next_)); ++next_) {
      if (pacer_.fast() && ++n > Pacer::kFastSlice) break;
      for (SensorSite site : sites_) {
        wire::SensorSample& s = out->emplace_back();
        s.set_site(static_cast<uint32_t>(site));
        s.set_device_time_us(static_cast<int64_t>(next_ * 1e6 / track_.rate));
        s.set_host_time_us(pacer_.HostTime(Offset(next_)));
        ReadingToWire(track_.At(next_, site), &s);
        s.set_flags(wire::SAMPLE_GYRO_VALID);
        s.set_battery(0xC8);
      }
    }
    return next_ < track_.frame_count;
  }
  double Idle() const override { return pacer_.Wait(Offset(next_)); }
  SiteMask Sites() const override {
    SiteMask m;
    for (SensorSite site : sites_) m.set(static_cast<int>(site));
    return m;
  }

 private:
  double Offset(int frame) const { return frame / track_.rate; }
  SensorTrack track_;
  std::vector<SensorSite> sites_;
  Pacer pacer_;
  int next_ = 0;
};

}  // namespace

Result<std::unique_ptr<SampleSource>> CreateSimulatedSource(const SimulationOptions& options) {
  Result<std::vector<SkeletonMapping>> mappings = LoadMappings(options.skeleton_dir);
  if (!mappings) return mappings.error();
  Result<SensorSet> set = ParseSensorSet(options.sensor_set);
  if (!set) return set.error();
  Result<PreparedTake> take = PrepareTake(options.take, *mappings, options.rate);
  if (!take) return take.error();
  SensorTrack track =
      ComputeVirtualSensors(take->global, options.rate, take->joints, *take->mapping);
  ApplyNoise(options.noise, TakeNoiseSeed(options.seed, options.take.filename().string()),
             take->mapping->up, &track);
  return std::unique_ptr<SampleSource>(
      std::make_unique<SimulatedSource>(std::move(track), set->sites, options.fast));
}

}  // namespace posewatch
