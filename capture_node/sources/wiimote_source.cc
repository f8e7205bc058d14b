#include "capture_node/sources/wiimote_source.h"

#include "capture_node/sources/host_clock.h"
#include "proto/wire_convert.h"

namespace posewatch {

uint8_t RoleLeds(SensorSite site) {
  switch (site) {
    case SensorSite::kLeftWrist:
      return 0x10;
    case SensorSite::kRightWrist:
      return 0x20;
    case SensorSite::kLeftAnkle:
      return 0x40;
    case SensorSite::kRightAnkle:
      return 0x80;
    case SensorSite::kChest:
      return 0x90;  // the outer two
    default:
      return 0x60;  // the inner two: any other site
  }
}

Result<std::vector<SensorSite>> AssignRolesByButton(std::vector<WiimoteDriver*> drivers,
                                                    const std::vector<SensorSite>& sites,
                                                    const Logger& prompt) {
  if (sites.size() > drivers.size()) {
    return Error{std::to_string(sites.size()) + " roles to assign but only " +
                 std::to_string(drivers.size()) + " remotes found"};
  }
  std::vector<SensorSite> roles(drivers.size(), SensorSite::kChest);
  std::vector<bool> taken(drivers.size(), false);
  for (SensorSite site : sites) {
    prompt("press A on the " + std::string(SiteName(site)) + " remote");
    int chosen = -1;
    while (chosen < 0) {
      bool any_alive = false;
      for (size_t d = 0; d < drivers.size() && chosen < 0; ++d) {
        if (taken[d]) continue;
        WiimoteSample s;
        Result<PollResult> r = drivers[d]->Poll(5, &s);
        if (!r) return r.error();
        if (*r == PollResult::kGone) continue;
        any_alive = true;
        if (*r == PollResult::kSample && (s.buttons & wiimote::kButtonA))
          chosen = static_cast<int>(d);
      }
      if (!any_alive && chosen < 0) {
        return Error{"no remote left to take the " + std::string(SiteName(site)) + " role"};
      }
    }
    taken[chosen] = true;
    roles[chosen] = site;
    if (Status s = drivers[chosen]->transport()->Write(wiimote::LedsReport(RoleLeds(site))); !s) {
      return s.error();
    }
  }
  return roles;
}

namespace {

class WiimoteSource : public SampleSource {
 public:
  struct Slot {
    Remote remote;
    std::unique_ptr<WiimoteDriver> driver;
    BodyStream body;
    bool up = false;
    bool reported_down = false;
    int64_t retry_at_us = 0;
  };

  WiimoteSource(std::vector<Slot> slots, const WiimoteSourceOptions& options, Logger log)
      : slots_(std::move(slots)), options_(options), log_(std::move(log)), start_(clock_.Now()) {}

  Result<bool> Poll(std::vector<wire::SensorSample>* out) override {
    bool any_left = false;
    for (Slot& slot : slots_) {
      if (!slot.up && !Revive(&slot)) {
        if (!slot.reported_down) any_left = true;
        continue;
      }
      any_left = true;
      WiimoteSample raw;
      Result<PollResult> r = slot.driver->Poll(options_.poll_timeout_ms, &raw);
      if (!r) return r.error();
      if (*r == PollResult::kGone) {
        log_(std::string(SiteName(slot.remote.site)) + " remote lost (" +
             slot.remote.transport->Describe() + "); waiting for it to return");
        slot.up = false;
        slot.retry_at_us = WallClockMicros();
        continue;
      }
      if (*r != PollResult::kSample) continue;
      const int64_t host = options_.script_times ? start_ + raw.time_us : clock_.Now();
      std::optional<SensorReading> reading =
          slot.body.Push(raw.time_us * 1e-6, raw.accel, raw.gyro_valid ? raw.gyro : glm::dvec3(0));
      if (!reading) continue;  // still in the T-pose rest period
      wire::SensorSample& s = out->emplace_back();
      s.set_site(static_cast<uint32_t>(slot.remote.site));
      s.set_device_time_us(raw.time_us);
      s.set_host_time_us(host);
      ReadingToWire(*reading, &s);
      s.set_buttons(raw.buttons);
      s.set_battery(raw.battery);
      uint32_t flags = raw.gyro_valid ? wire::SAMPLE_GYRO_VALID : 0;
      if (raw.gyro_fast[0]) flags |= wire::SAMPLE_GYRO_FAST_PITCH;
      if (raw.gyro_fast[1]) flags |= wire::SAMPLE_GYRO_FAST_ROLL;
      if (raw.gyro_fast[2]) flags |= wire::SAMPLE_GYRO_FAST_YAW;
      if (raw.battery_low) flags |= wire::SAMPLE_BATTERY_LOW;
      s.set_flags(flags);
    }
    return any_left;
  }

  double Idle() const override { return 0; }  // reads block for poll_timeout_ms
  SiteMask Sites() const override {
    SiteMask m;
    for (const Slot& slot : slots_) m.set(static_cast<int>(slot.remote.site));
    return m;
  }

 private:
  // Reopens and restarts a lost remote, at most once per retry period.
  bool Revive(Slot* slot) {
    if (slot->reported_down || WallClockMicros() < slot->retry_at_us) return false;
    slot->retry_at_us = WallClockMicros() + static_cast<int64_t>(options_.retry_seconds * 1e6);
    Result<bool> back = slot->remote.transport->Reopen();
    if (!back || !*back) {
      // A script that has ended will not come back.
      if (options_.script_times) slot->reported_down = true;
      return false;
    }
    if (Status s = slot->driver->Initialize(); !s) {
      log_(s.error().message);
      return false;
    }
    log_(std::string(SiteName(slot->remote.site)) +
         " remote back: " + slot->remote.transport->Describe());
    slot->body = BodyStream(options_.body);
    slot->up = true;
    return true;
  }

  std::vector<Slot> slots_;
  WiimoteSourceOptions options_;
  Logger log_;
  HostClock clock_;
  int64_t start_;
};

}  // namespace

Result<std::unique_ptr<SampleSource>> CreateWiimoteSource(std::vector<Remote> remotes,
                                                          const WiimoteSourceOptions& options,
                                                          Logger log) {
  std::vector<WiimoteSource::Slot> slots;
  for (Remote& r : remotes) {
    WiimoteSource::Slot slot{std::move(r), nullptr, BodyStream(options.body)};
    slot.driver =
        std::make_unique<WiimoteDriver>(slot.remote.transport.get(), RoleLeds(slot.remote.site));
    if (Status s = slot.driver->Initialize(); !s) return s.error();
    slot.up = true;
    log(std::string(SiteName(slot.remote.site)) +
        " remote ready: " + slot.remote.transport->Describe() +
        (slot.driver->state().motion_plus ? ", MotionPlus" : ", no MotionPlus"));
    slots.push_back(std::move(slot));
  }
  return std::unique_ptr<SampleSource>(
      std::make_unique<WiimoteSource>(std::move(slots), options, std::move(log)));
}

}  // namespace posewatch
