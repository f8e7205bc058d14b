#include "server/cluster/jetstream_samples.h"

#include <nats/nats.h>

#include <xxhash.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <set>

namespace posewatch {
namespace {

constexpr const char* kStream = "PW_SAMPLES";
constexpr const char* kSubjects = "pw.samples.>";

int64_t Millis(double seconds) {
  return static_cast<int64_t>(seconds * 1e3);
}

// "SITE:SEQUENCE,..." of the sites with a sequence ("-": none), and back
// (anything else holds nothing).
std::string PositionsText(const SitePositions& p) {
  std::string text;
  for (int site = 0; site < kSensorSiteCount; ++site) {
    if (!p[site]) continue;
    text += (text.empty() ? "" : ",") + std::to_string(site) + ":" + std::to_string(p[site]);
  }
  return text.empty() ? "-" : text;  // a header's value is never empty
}

SitePositions ParsePositions(const char* text) {
  SitePositions p{};
  for (const char* at = text; at && *at;) {
    char* end = nullptr;
    const unsigned long site = std::strtoul(at, &end, 10);
    if (*end != ':') break;
    const unsigned long long sequence = std::strtoull(end + 1, &end, 10);
    if (site < static_cast<unsigned long>(kSensorSiteCount)) p[site] = sequence;
    if (*end != ',') break;
    at = end + 1;
  }
  return p;
}

}  // namespace

class JetStreamSamples::Replica : public SampleReplica {
 public:
  Replica(JetStreamSamples& owner, uint64_t id, std::string session_id,
          std::function<void()> changed)
      : owner_(owner), id_(id), session_id_(std::move(session_id)), changed_(std::move(changed)) {}
  ~Replica() override {
    std::lock_guard lock(owner_.mutex_);
    owner_.replicas_.erase(id_);
  }
  const std::string& session_id() const { return session_id_; }

  uint64_t Publish(uint64_t run_id, const wire::SampleBatch& fresh,
                   const SitePositions& from) override {
    uint64_t number;
    {
      std::lock_guard lock(owner_.mutex_);
      number = ++published_;
    }
    std::string data;
    fresh.SerializeToString(&data);
    // By content: the same batch stored again (a server restarted before it
    // was replicated) is kept once; a resend split otherwise is another message.
    char hash[17];
    std::snprintf(hash, sizeof hash, "%016llx",
                  static_cast<unsigned long long>(XXH3_64bits(data.data(), data.size())));
    const std::string id = session_id_ + "/" + std::to_string(run_id) + "/" + hash;
    const std::string subject = Subject(session_id_, run_id);
    natsMsg* msg = nullptr;
    natsStatus s =
        natsMsg_Create(&msg, subject.c_str(), nullptr, data.data(), static_cast<int>(data.size()));
    if (s == NATS_OK) s = natsMsgHeader_Set(msg, kRunHeader, std::to_string(run_id).c_str());
    if (s == NATS_OK) s = natsMsgHeader_Set(msg, kFromHeader, PositionsText(from).c_str());
    const std::string number_text = std::to_string(id_) + ":" + std::to_string(number);
    if (s == NATS_OK) s = natsMsgHeader_Set(msg, kNumberHeader, number_text.c_str());
    jsPubOptions options;
    jsPubOptions_Init(&options);
    options.MsgId = id.c_str();
    options.MaxWait = Millis(owner_.options_.publish_timeout_seconds);
    if (s == NATS_OK) s = js_PublishMsgAsync(owner_.js_, &msg, &options);
    natsMsg_Destroy(msg);  // nothing, once the library has taken it
    if (s != NATS_OK) {
      std::lock_guard lock(owner_.mutex_);
      Acknowledged(number, "cannot publish to " + subject + ": " + NatsWhy(s));
    }
    return number;
  }

  Result<uint64_t> Held() override {
    std::lock_guard lock(owner_.mutex_);
    if (failed_) return *failed_;
    return held_;
  }

  void Forget() override {
    std::lock_guard lock(owner_.mutex_);
    floor_ = held_ = published_;
    ahead_.clear();
    failed_.reset();
  }

  Result<ReplicatedRun> Run(uint64_t run_id,
                            const std::function<bool(wire::SampleBatch&)>& take) override {
    // Read up to the run's newest message, through an ordered consumer of its own.
    const std::string subject = Subject(session_id_, run_id);
    ReplicatedRun run;
    natsMsg* msg = nullptr;
    jsErrCode code = static_cast<jsErrCode>(0);
    natsStatus s = js_GetLastMsg(&msg, owner_.js_, kStream, subject.c_str(), nullptr, &code);
    if (s != NATS_OK) {
      if (code == JSNoMessageFoundErr) return run;
      return Error{"JetStream: cannot read the last message of " + subject + ": " + NatsWhy(s)};
    }
    const uint64_t end = natsMsg_GetSequence(msg);
    natsMsg_Destroy(msg);
    jsSubOptions options;
    jsSubOptions_Init(&options);
    options.Stream = kStream;
    options.Ordered = true;
    natsSubscription* sub = nullptr;
    s = js_SubscribeSync(&sub, owner_.js_, subject.c_str(), nullptr, &options, &code);
    // Every usable message of the run, in the stream's order: what it
    // holds is its samples' own sequences, not anything a header says.
    struct Stored {
      uint64_t sequence = 0;  // the stream's
      SitePositions from, held;
    };
    // A batch follows on when it starts at or before what the batches taken
    // hold, site by site (a resend may overlap). One stored after a gap
    // waits until the gap is filled (the resend of a lost publish comes
    // after the batches that followed it), and is read again then: only
    // where it stands waits, not its samples. What never follows on is not held.
    std::vector<Stored> waiting;
    const auto follows = [&run](const Stored& m) {
      for (int site = 0; site < kSensorSiteCount; ++site)
        if (m.from[site] > run.held[site]) return false;
      return true;
    };
    bool stopped = false;  // by TAKE
    const auto take_it = [&](const Stored& m, wire::SampleBatch& batch) {
      for (int site = 0; site < kSensorSiteCount; ++site)
        run.held[site] = std::max(run.held[site], m.held[site]);
      ++run.batches;
      stopped = !take(batch);
    };
    // A waiting message, read again by its sequence.
    const auto read_again = [&](const Stored& m, wire::SampleBatch* batch) -> Status {
      natsMsg* again = nullptr;
      natsStatus got = js_GetMsg(&again, owner_.js_, kStream, m.sequence, nullptr, nullptr);
      if (got != NATS_OK) {
        return Error{"JetStream: cannot read " + subject + " message " +
                     std::to_string(m.sequence) + " again: " + NatsWhy(got)};
      }
      const bool parsed =
          batch->ParseFromArray(natsMsg_GetData(again), natsMsg_GetDataLength(again));
      natsMsg_Destroy(again);
      if (!parsed)
        return Error{"JetStream: " + subject + " message " + std::to_string(m.sequence) +
                     " changed"};
      return {};
    };
    Status reread;
    for (uint64_t at = 0; s == NATS_OK && at < end && !stopped;) {
      s = natsSubscription_NextMsg(&msg, sub, Millis(owner_.options_.publish_timeout_seconds));
      if (s != NATS_OK) break;
      jsMsgMetaData* meta = nullptr;
      // A message without a stream sequence: not one to read again by it,
      // and nothing more to read after it.
      const bool sequenced = natsMsg_GetMetaData(&meta, msg) == NATS_OK;
      at = sequenced ? meta->Sequence.Stream : end;
      if (sequenced) jsMsgMetaData_Destroy(meta);
      const char* from = nullptr;
      Stored m;
      m.sequence = at;
      wire::SampleBatch batch;
      bool usable = sequenced && natsMsgHeader_Get(msg, kFromHeader, &from) == NATS_OK &&
                    batch.ParseFromArray(natsMsg_GetData(msg), natsMsg_GetDataLength(msg));
      if (usable) m.held = m.from = ParsePositions(from);
      for (int i = 0; usable && i < batch.samples_size(); ++i) {
        const wire::SensorSample& sample = batch.samples(i);
        usable = sample.site() < static_cast<uint32_t>(kSensorSiteCount);
        if (usable) m.held[sample.site()] = std::max(m.held[sample.site()], sample.sequence());
      }
      natsMsg_Destroy(msg);
      run.unusable += !usable;
      if (!usable) continue;
      if (!follows(m)) {
        waiting.push_back(m);
        continue;
      }
      take_it(m, batch);
      // What waited for it may follow on now, in the stream's order.
      for (bool took = true; took && reread && !stopped;) {
        took = false;
        for (auto w = waiting.begin(); w != waiting.end() && reread && !stopped;) {
          if (!follows(*w)) {
            ++w;
            continue;
          }
          reread = read_again(*w, &batch);
          if (!reread) break;
          take_it(*w, batch);
          w = waiting.erase(w);
          took = true;
        }
      }
      if (!reread) break;
    }
    run.after_gap = waiting.size();
    natsSubscription_Destroy(sub);
    if (!reread) return reread.error();
    if (stopped) return Error{"JetStream: reading " + subject + " was stopped by its reader"};
    if (s != NATS_OK) return Error{"JetStream: cannot read " + subject + ": " + NatsWhy(s)};
    return run;
  }

  // JetStream's answer to publish NUMBER: held, or WHY not. Under the owner's mutex.
  void Acknowledged(uint64_t number, const std::string& why) {
    if (number <= floor_) return;  // forgotten: sent again since
    if (!why.empty()) {
      if (!failed_) failed_ = Error{"JetStream: " + why};
    } else if (number == held_ + 1) {
      held_ = number;
      while (!ahead_.empty() && *ahead_.begin() == held_ + 1) {
        held_ = *ahead_.begin();
        ahead_.erase(ahead_.begin());
      }
    } else {
      ahead_.insert(number);
    }
    changed_();
  }

 private:
  JetStreamSamples& owner_;
  const uint64_t id_;  // in the number header: acknowledgements find their replica by it
  const std::string session_id_;
  const std::function<void()> changed_;
  // Under the owner's mutex.
  uint64_t published_ = 0;
  uint64_t floor_ = 0;        // numbers up to this no longer count (Forget)
  uint64_t held_ = 0;         // every number up to this is held
  std::set<uint64_t> ahead_;  // held, after one that is not yet
  std::optional<Error> failed_;
};

struct JetStreamSamples::Callbacks {
  static void OnAck(jsCtx*, natsMsg* msg, jsPubAck*, jsPubAckErr* error, void* closure) {
    auto* self = static_cast<JetStreamSamples*>(closure);
    const char* number = nullptr;
    if (natsMsgHeader_Get(msg, kNumberHeader, &number) == NATS_OK) {
      // "REPLICA:NUMBER", as Publish writes it.
      char* end = nullptr;
      const uint64_t replica = std::strtoull(number, &end, 10);
      std::lock_guard lock(self->mutex_);
      auto it = self->replicas_.find(replica);
      if (*end == ':' && it != self->replicas_.end()) {
        std::string why;
        if (error) {
          why = "the stream did not take a batch of " + std::string(natsMsg_GetSubject(msg)) +
                ": " + (error->ErrText ? error->ErrText : natsStatus_GetText(error->Err));
        }
        it->second->Acknowledged(std::strtoull(end + 1, nullptr, 10), why);
      }
    }
    natsMsg_Destroy(msg);
  }
};

std::string JetStreamSamples::Subject(const std::string& session_id, uint64_t run_id) {
  return "pw.samples." + SubjectToken(session_id) + "." + std::to_string(run_id);
}

Result<std::unique_ptr<JetStreamSamples>> JetStreamSamples::Create(NatsConnection& connection,
                                                                   const JetStreamOptions& options,
                                                                   bool* lasting) {
  if (lasting) *lasting = false;
  std::unique_ptr<JetStreamSamples> self(new JetStreamSamples(options));
  const std::string& urls = connection.urls();
  jsOptions js_options;
  jsOptions_Init(&js_options);
  js_options.Wait = Millis(options.publish_timeout_seconds);
  js_options.PublishAsync.AckHandler = &Callbacks::OnAck;
  js_options.PublishAsync.AckHandlerClosure = self.get();
  natsStatus s = natsConnection_JetStream(&self->js_, connection.get(), &js_options);
  if (s != NATS_OK) return Error{"NATS at " + urls + ": no JetStream context: " + NatsWhy(s)};

  jsStreamConfig config;
  jsStreamConfig_Init(&config);
  config.Name = kStream;
  const char* subjects[] = {kSubjects};
  config.Subjects = subjects;
  config.SubjectsLen = 1;
  config.Storage = js_FileStorage;
  config.Replicas = options.replicas;
  config.Duplicates = static_cast<int64_t>(options.duplicate_window_seconds * 1e9);
  config.MaxAge = static_cast<int64_t>(options.max_age_days * 86400e9);
  jsStreamInfo* info = nullptr;
  jsErrCode code = static_cast<jsErrCode>(0);
  s = js_AddStream(&info, self->js_, &config, nullptr, &code);
  if (s != NATS_OK && code == JSStreamNameExistErr) {
    // Made by another server with other settings: this one's would change
    // them for all (one server's default of 1 replica for a cluster's 3).
    s = js_GetStreamInfo(&info, self->js_, kStream, nullptr, &code);
    const auto settings = [](const jsStreamConfig& c) {
      return std::to_string(c.Replicas) + " replicas, samples kept " +
             std::to_string(c.MaxAge / 1e9 / 86400) + " days, duplicates dropped for " +
             std::to_string(c.Duplicates / 1e9) + " s";
    };
    if (s == NATS_OK && settings(*info->Config) != settings(config)) {
      const std::string has = settings(*info->Config);
      jsStreamInfo_Destroy(info);
      if (lasting) *lasting = true;
      return Error{"NATS at " + urls + ": stream " + kStream + " has " + has +
                   "; this server asks for " + settings(config) +
                   ": every server must ask for the same (--nats-replicas, and the same "
                   "posewatch version)"};
    }
  }
  jsStreamInfo_Destroy(info);
  if (s != NATS_OK) {
    // JetStream's refusal is for good, but for a cluster short of nodes (or
    // busy electing): a stream of 3 copies on a standalone server never comes.
    const bool passes = code == 0 || code == JSClusterNoPeersErr || code == JSClusterNotAvailErr ||
                        code == JSInsufficientResourcesErr;
    if (lasting) *lasting = !passes;
    return Error{"NATS at " + urls + ": cannot make stream " + kStream + " (" +
                 std::to_string(options.replicas) + " replicas): " + NatsWhy(s)};
  }
  return self;
}

JetStreamSamples::~JetStreamSamples() {
  // Acknowledgements still on their way are let in first: their callback
  // uses this object.
  jsPubOptions options;
  jsPubOptions_Init(&options);
  options.MaxWait = 1000;
  js_PublishAsyncComplete(js_, &options);
  jsCtx_Destroy(js_);
}

Result<std::unique_ptr<SampleReplica>> JetStreamSamples::Open(const std::string& session_id,
                                                              std::function<void()> changed) {
  std::lock_guard lock(mutex_);
  for (const auto& [id, open] : replicas_) {
    if (open->session_id() == session_id) {
      return Error{"JetStream: session " + session_id + " is replicated already"};
    }
  }
  auto replica =
      std::make_unique<Replica>(*this, ++last_replica_id_, session_id, std::move(changed));
  replicas_.emplace(last_replica_id_, replica.get());
  return std::unique_ptr<SampleReplica>(std::move(replica));
}

}  // namespace posewatch
