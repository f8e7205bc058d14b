#include "capture_node/wiimote/wiimote_driver.h"

namespace posewatch {
namespace {

using namespace wiimote;

constexpr int kReplyTimeoutMs = 1000;
constexpr uint32_t kMotionPlusInactive = 0xA600FA;
constexpr uint32_t kMotionPlusActive = 0xA400FA;
constexpr uint8_t kMotionPlusId[4] = {0xA6, 0x20, 0x00, 0x05};  // after 00 00
constexpr uint8_t kMotionPlusActiveId[4] = {0xA4, 0x20, 0x04, 0x05};

}  // namespace

Status WiimoteDriver::Send(const std::vector<uint8_t>& report) {
  return transport_->Write(report);
}

bool WiimoteDriver::WellFormed(const HidReport& r) {
  const int expected = r.size > 0 ? InputReportSize(r.bytes[0]) : 0;
  if (expected == 0 || r.size != expected) {
    ++state_.malformed_reports;
    return false;
  }
  return true;
}

void WiimoteDriver::HandleStatus(const HidReport& r) {
  ++state_.status_reports;
  state_.battery_low = (r.bytes[3] & 0x01) != 0;
  state_.battery = r.bytes[6];
}

Result<HidReport> WiimoteDriver::Expect(uint8_t id, const char* what) {
  HidReport r;
  for (;;) {
    Result<ReadResult> got = transport_->Read(&r, kReplyTimeoutMs);
    if (!got) return got.error();
    if (*got == ReadResult::kGone) {
      return Error{transport_->Describe() + ": the remote went away while waiting for " + what};
    }
    if (*got == ReadResult::kTimeout) {
      return Error{transport_->Describe() + ": no " + what + " from the remote"};
    }
    if (!WellFormed(r)) continue;
    if (r.bytes[0] == id) return r;
    if (r.bytes[0] == kStatus) HandleStatus(r);
  }
}

Result<std::optional<std::vector<uint8_t>>> WiimoteDriver::ReadMemory(bool registers,
                                                                      uint32_t address,
                                                                      uint16_t size) {
  if (Status s = Send(ReadReport(registers, address, size)); !s) return s.error();
  std::vector<uint8_t> data;
  while (data.size() < size) {
    Result<HidReport> r = Expect(kReadReply, "memory read reply");
    if (!r) return r.error();
    const uint8_t se = r->bytes[3];
    if ((se & 0x0F) != 0) return std::optional<std::vector<uint8_t>>();
    const int length = (se >> 4) + 1;
    data.insert(data.end(), r->bytes.begin() + 6, r->bytes.begin() + 6 + length);
  }
  data.resize(size);
  return std::optional<std::vector<uint8_t>>(std::move(data));
}

Status WiimoteDriver::WriteRegister(uint32_t address, uint8_t value) {
  const uint8_t data[1] = {value};
  if (Status s = Send(WriteReport(true, address, data)); !s) return s;
  Result<HidReport> ack = Expect(kAcknowledge, "write acknowledgement");
  if (!ack) return ack.error();
  if (ack->bytes[4] != 0) {
    return Error{transport_->Describe() + ": the remote refused a register write (error " +
                 std::to_string(ack->bytes[4]) + ")"};
  }
  return {};
}

Status WiimoteDriver::StartMotionPlus() {
  Result<std::optional<std::vector<uint8_t>>> id = ReadMemory(true, kMotionPlusInactive, 6);
  if (!id) return id.error();
  const auto is = [](const std::vector<uint8_t>& got, const uint8_t* want) {
    return got[0] == 0 && got[1] == 0 && std::equal(want, want + 4, got.begin() + 2);
  };
  if (!*id || !is(**id, kMotionPlusId)) {
    // Already active (it answers at 0xA4) or absent: ask there.
    Result<std::optional<std::vector<uint8_t>>> active = ReadMemory(true, kMotionPlusActive, 6);
    if (!active) return active.error();
    state_.motion_plus = *active && is(**active, kMotionPlusActiveId);
    return {};
  }
  // The calibration lives at 0xA6 while the MotionPlus is inactive.
  Result<std::optional<std::vector<uint8_t>>> cal = ReadMemory(true, 0xA60020, 32);
  if (!cal) return cal.error();
  if (*cal) state_.gyro = ParseGyroCalibration(**cal);
  if (Status s = WriteRegister(0xA600F0, 0x55); !s) return s;
  if (Status s = WriteRegister(0xA600FE, 0x04); !s) return s;
  // Activation is announced with a status report.
  Result<HidReport> status = Expect(kStatus, "status report after MotionPlus activation");
  if (!status) return status.error();
  HandleStatus(*status);
  Result<std::optional<std::vector<uint8_t>>> active = ReadMemory(true, kMotionPlusActive, 6);
  if (!active) return active.error();
  if (!*active || !is(**active, kMotionPlusActiveId)) {
    return Error{transport_->Describe() + ": MotionPlus did not identify after activation"};
  }
  state_.motion_plus = true;
  return {};
}

Status WiimoteDriver::Initialize() {
  state_ = WiimoteState{};
  if (Status s = Send(LedsReport(leds_)); !s) return s;
  if (Status s = Send(StatusRequestReport()); !s) return s;
  Result<HidReport> status = Expect(kStatus, "status report");
  if (!status) return status.error();
  HandleStatus(*status);
  // Factory calibration: the first of the two EEPROM copies whose checksum holds.
  for (int block = 0; block < 2 && state_.accel_block < 0; ++block) {
    Result<std::optional<std::vector<uint8_t>>> bytes =
        ReadMemory(false, block == 0 ? 0x0016 : 0x0020, 10);
    if (!bytes) return bytes.error();
    if (!*bytes) continue;
    if (std::optional<AccelCalibration> c = ParseAccelCalibration(**bytes)) {
      state_.accel = *c;
      state_.accel_block = block;
    }
  }
  if (state_.accel_block < 0) {
    return Error{transport_->Describe() +
                 ": neither EEPROM calibration block has a valid checksum"};
  }
  if (Status s = StartMotionPlus(); !s) return s;
  return Send(ModeReport(kButtonsAccelExt16));
}

Result<PollResult> WiimoteDriver::Poll(int timeout_ms, WiimoteSample* out) {
  HidReport r;
  Result<ReadResult> got = transport_->Read(&r, timeout_ms);
  if (!got) return got.error();
  if (*got == ReadResult::kGone) return PollResult::kGone;
  if (*got == ReadResult::kTimeout || !WellFormed(r)) return PollResult::kNothing;
  switch (r.bytes[0]) {
    case kStatus:
      HandleStatus(r);
      if (Status s = Send(ModeReport(kButtonsAccelExt16)); !s) return s.error();
      return PollResult::kNothing;
    case kButtonsAccel:
    case kButtonsAccelExt16:
    case kButtonsAccelIrExt6: {
      const CoreData core = DecodeCore(r.view());
      *out = WiimoteSample{};
      out->time_us = r.time_us;
      out->buttons = core.buttons;
      out->accel = CalibratedAccel(core.accel, state_.accel);
      out->battery = state_.battery;
      out->battery_low = state_.battery_low;
      const int ext = r.bytes[0] == kButtonsAccelExt16    ? 6
                      : r.bytes[0] == kButtonsAccelIrExt6 ? 16
                                                          : -1;
      if (ext > 0 && state_.motion_plus) {
        if (auto mp = DecodeMotionPlus(r.view().subspan(ext, 6))) {
          out->gyro = CalibratedGyro(*mp, state_.gyro);
          out->gyro_valid = true;
          for (int k = 0; k < 3; ++k) out->gyro_fast[k] = !mp->slow[k];
        }
      }
      return PollResult::kSample;
    }
    default:
      return PollResult::kNothing;  // buttons-only, stray replies and acknowledgements
  }
}

}  // namespace posewatch
