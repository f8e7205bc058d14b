#include "capture_node/uplink/spool.h"

#include <random>
#include <sstream>

#include "common/sensors/sensor_sites.h"
#include "common/util/file_io.h"
#include "proto/wire_convert.h"

namespace posewatch {
namespace {

constexpr size_t kCompactAfter = 100000;              // samples logged before the log is restarted
constexpr uint64_t kMaxSequence = uint64_t{1} << 62;  // 10^9 years of samples at 100 Hz

}  // namespace

Result<std::unique_ptr<Spool>> Spool::Open(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Error{dir.string() + ": cannot create the spool folder: " + ec.message()};
  std::unique_ptr<Spool> spool(new Spool(dir));
  if (Status s = spool->Load(); !s) return s.error();
  return spool;
}

Status Spool::Load() {
  const auto state_path = dir_ / "state";
  std::error_code ec;
  if (std::filesystem::exists(state_path, ec)) {
    Result<std::string> text = ReadFile(state_path);
    if (!text) return text.error();
    std::istringstream in(*text);
    std::string key;
    int line = 0;
    for (std::string row; std::getline(in, row);) {
      ++line;
      std::istringstream fields(row);
      if (!(fields >> key)) continue;
      uint64_t a = 0, b = 0;
      const bool ok = key == "run" ? static_cast<bool>(fields >> run_id_)
                                   : static_cast<bool>(fields >> a >> b) && a < next_.size();
      if (!ok || (key != "run" && key != "next" && key != "acked")) {
        return Error{state_path.string() + ":" + std::to_string(line) + ": cannot read '" + row +
                     "'"};
      }
      if (key == "next") next_[a] = b;
      if (key == "acked") acked_[a] = b;
    }
  }
  if (run_id_ == 0) run_id_ = std::random_device{}() * 0x100000000ull + std::random_device{}() + 1;
  const auto log_path = dir_ / "pending.pwlog";
  if (std::filesystem::exists(log_path, ec)) {
    Result<SampleLog> log = ReadSampleLog(log_path);
    if (!log) return log.error();
    for (const wire::SampleBatch& b : log->batches) {
      for (const wire::SensorSample& s : b.samples()) {
        if (s.site() >= next_.size()) continue;
        next_[s.site()] = std::max(next_[s.site()], s.sequence() + 1);
        if (s.sequence() > acked_[s.site()]) pending_.push_back(s);
      }
    }
    logged_since_compaction_ = pending_.size();
  }
  for (auto& n : next_) n = std::max<uint64_t>(n, 1);
  resumed_ = next_;
  if (Status s = log_.Open(log_path, false); !s) return s;
  return SaveState();
}

Status Spool::SaveState() {
  std::ostringstream out;
  out << "run " << run_id_ << "\n";
  for (size_t s = 0; s < next_.size(); ++s) {
    if (next_[s] > 1) out << "next " << s << " " << next_[s] << "\n";
    if (acked_[s] > 0) out << "acked " << s << " " << acked_[s] << "\n";
  }
  state_saved_us_ = WallClockMicros();
  return WriteFileAtomically(dir_ / "state", out.str());
}

Status Spool::Add(std::vector<wire::SensorSample>* samples) {
  wire::SampleBatch batch;
  for (wire::SensorSample& s : *samples) {
    if (s.site() >= next_.size())
      return Error{"sample for an unknown site " + std::to_string(s.site())};
    s.set_sequence(next_[s.site()]++);
    *batch.add_samples() = s;
  }
  // On disk first: a sample the log could not take is not sent either.
  if (Status st = log_.Append(batch); !st) {
    for (const wire::SensorSample& s : *samples) --next_[s.site()];
    return st;
  }
  pending_.insert(pending_.end(), samples->begin(), samples->end());
  logged_since_compaction_ += samples->size();
  return {};
}

Status Spool::CheckHeld(const google::protobuf::RepeatedPtrField<wire::StreamPosition>& got) const {
  for (const wire::StreamPosition& p : got) {
    if (p.site() >= next_.size() || p.sequence() < next_[p.site()]) continue;
    const std::string site = p.site() < static_cast<uint32_t>(kSensorSiteCount)
                                 ? std::string(SiteName(SensorSite(p.site())))
                                 : "site " + std::to_string(p.site());
    return Error{"the server holds " + site + " samples up to sequence " +
                 std::to_string(p.sequence()) + ", but this node made only " +
                 std::to_string(next_[p.site()] - 1) +
                 ": another device sends under this node's credential and run"};
  }
  return {};
}

Result<std::string> Spool::Rebase(
    const google::protobuf::RepeatedPtrField<wire::StreamPosition>& held) {
  // On the first welcome since the spool was opened, what the server holds
  // from the resume point on was not sent by this process: a tail the log
  // lost. Later, only numbers this node never made can be another's.
  const std::array<uint64_t, 16> from = rebased_once_ ? next_ : resumed_;
  std::array<uint64_t, 16> next = next_;
  std::array<bool, 16> moves{};
  std::string said;
  for (const wire::StreamPosition& p : held) {
    const uint32_t site = p.site();
    if (site >= static_cast<uint32_t>(kSensorSiteCount) || p.sequence() < from[site]) continue;
    // A server's word, checked: numbering on past this would wrap around.
    if (p.sequence() >= kMaxSequence) {
      return Error{"welcome: sequence " + std::to_string(p.sequence()) + " of " +
                   std::string(SiteName(SensorSite(site))) + " is out of range"};
    }
    moves[site] = true;
    next[site] = p.sequence() + 1;
    said += (said.empty() ? "" : "; ") + std::string(SiteName(SensorSite(site))) +
            ": the server holds up to " + std::to_string(p.sequence()) + ", this node had " +
            std::to_string(next_[site] - 1) + " from " + std::to_string(from[site]);
  }
  if (said.empty()) {
    rebased_once_ = true;
    return said;
  }
  // The new numbering goes to the disk first (synced: it is what a power
  // cut must find); memory and state follow only once it is there.
  wire::SampleBatch renumbered;
  std::array<uint64_t, 16> numbered = next;
  for (const wire::SensorSample& s : pending_) {
    if (!moves[s.site()] || s.sequence() < from[s.site()]) continue;
    *renumbered.add_samples() = s;
    renumbered.mutable_samples()->rbegin()->set_sequence(numbered[s.site()]++);
  }
  if (renumbered.samples_size() > 0) {
    if (Status st = log_.Append(renumbered); !st) return st.error();
    if (Status st = log_.Sync(); !st) return st.error();
  }
  int i = 0;
  for (wire::SensorSample& s : pending_) {
    if (!moves[s.site()] || s.sequence() < from[s.site()]) continue;
    s.set_sequence(renumbered.samples(i++).sequence());
  }
  for (int site = 0; site < kSensorSiteCount; ++site) {
    if (!moves[site]) continue;
    // Below the taken numbers the server holds what the spool has.
    acked_[site] = next[site] - 1;
    next_[site] = numbered[site];
  }
  logged_since_compaction_ += static_cast<size_t>(renumbered.samples_size());
  rebased_once_ = true;
  if (Status st = SaveState(); !st) return st.error();
  return said + "; " + std::to_string(renumbered.samples_size()) +
         " unsent samples numbered on from there (a spool tail lost to a power cut, or another "
         "device sending under this node's credential)";
}

Result<size_t> Spool::Acknowledge(
    const google::protobuf::RepeatedPtrField<wire::StreamPosition>& got) {
  for (const wire::StreamPosition& p : got) {
    if (p.site() < acked_.size()) acked_[p.site()] = std::max(acked_[p.site()], p.sequence());
  }
  // The server receives in the spool's order, so what it has is a prefix;
  // popping only that prefix keeps each ack as cheap as what it drops (a
  // long outage leaves a long spool) and the uplink's count of what is sent
  // in step. An acknowledged sample behind an unacknowledged one is resent
  // later, and the server ignores it.
  size_t dropped = 0;
  while (!pending_.empty() && pending_.front().sequence() <= acked_[pending_.front().site()]) {
    pending_.pop_front();
    ++dropped;
  }
  if (pending_.empty() && logged_since_compaction_ > kCompactAfter) {
    // Everything is acknowledged: the log can start again (state first, so
    // the sequence numbers survive a crash in between).
    if (Status s = SaveState(); !s) return s.error();
    if (Status s = log_.Open(dir_ / "pending.pwlog", true); !s) return s.error();
    logged_since_compaction_ = 0;
  } else if (WallClockMicros() - state_saved_us_ > 500000) {
    if (Status s = SaveState(); !s) return s.error();
  }
  return dropped;
}

}  // namespace posewatch
