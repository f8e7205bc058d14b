#include "server/cluster/jetstream_samples.h"

#include <nats/nats.h>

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

}  // namespace

class JetStreamSamples::Replica : public SampleReplica {
 public:
  Replica(JetStreamSamples& owner, std::string session_id, std::function<void()> changed)
      : owner_(owner),
        session_id_(std::move(session_id)),
        subject_(Subject(session_id_)),
        changed_(std::move(changed)) {}
  ~Replica() override {
    std::lock_guard lock(owner_.mutex_);
    owner_.by_subject_.erase(subject_);
  }
  const std::string& subject() const { return subject_; }

  uint64_t Publish(uint64_t run_id, const wire::SampleBatch& fresh,
                   const SitePositions& held) override {
    uint64_t number;
    {
      std::lock_guard lock(owner_.mutex_);
      number = ++published_;
    }
    fresh.SerializeToString(&data_);
    // The same batch stored again (a server restarted before it was
    // replicated) has the same id, so JetStream keeps one copy.
    std::string id = session_id_ + "/" + std::to_string(run_id);
    SitePositions first{};
    for (const wire::SensorSample& s : fresh.samples()) {
      if (s.site() < static_cast<uint32_t>(kSensorSiteCount) && first[s.site()] == 0)
        first[s.site()] = s.sequence();
    }
    for (int site = 0; site < kSensorSiteCount; ++site) {
      if (first[site]) id += "/" + std::to_string(site) + ":" + std::to_string(first[site]);
    }
    std::string held_text;
    for (int site = 0; site < kSensorSiteCount; ++site) {
      if (!held[site]) continue;
      if (!held_text.empty()) held_text += ",";
      held_text += std::to_string(site) + ":" + std::to_string(held[site]);
    }
    natsMsg* msg = nullptr;
    natsStatus s = natsMsg_Create(&msg, subject_.c_str(), nullptr, data_.data(),
                                  static_cast<int>(data_.size()));
    if (s == NATS_OK) s = natsMsgHeader_Set(msg, kRunHeader, std::to_string(run_id).c_str());
    if (s == NATS_OK && !held_text.empty())
      s = natsMsgHeader_Set(msg, kHeldHeader, held_text.c_str());
    if (s == NATS_OK) s = natsMsgHeader_Set(msg, kNumberHeader, std::to_string(number).c_str());
    jsPubOptions options;
    jsPubOptions_Init(&options);
    options.MsgId = id.c_str();
    options.MaxWait = Millis(owner_.options_.publish_timeout_seconds);
    if (s == NATS_OK) s = js_PublishMsgAsync(owner_.js_, &msg, &options);
    natsMsg_Destroy(msg);  // nothing, once the library has taken it
    if (s != NATS_OK)
      Acknowledged(number, "cannot publish to " + subject_ + ": " + NatsWhy(s), true);
    return number;
  }

  Result<uint64_t> Held() override {
    std::lock_guard lock(owner_.mutex_);
    if (failed_) return *failed_;
    return held_;
  }

  void Wait(double seconds) override {
    jsPubOptions options;
    jsPubOptions_Init(&options);
    options.MaxWait = Millis(seconds);
    js_PublishAsyncComplete(owner_.js_, &options);  // a timeout leaves Held() as it is
  }

  void Forget() override {
    std::lock_guard lock(owner_.mutex_);
    floor_ = held_ = published_;
    ahead_.clear();
    failed_.reset();
  }

  Result<SitePositions> HeldOfRun(uint64_t run_id) override {
    natsMsg* msg = nullptr;
    jsErrCode code = static_cast<jsErrCode>(0);
    natsStatus s = js_GetLastMsg(&msg, owner_.js_, kStream, subject_.c_str(), nullptr, &code);
    if (s != NATS_OK) {
      if (code == JSNoMessageFoundErr) return SitePositions{};
      return Error{"JetStream: cannot read the last message of " + subject_ + ": " + NatsWhy(s)};
    }
    SitePositions held{};
    const char* run = nullptr;
    const char* text = nullptr;
    const bool same_run = natsMsgHeader_Get(msg, kRunHeader, &run) == NATS_OK &&
                          std::strtoull(run, nullptr, 10) == run_id;
    if (same_run && natsMsgHeader_Get(msg, kHeldHeader, &text) == NATS_OK) {
      // "SITE:SEQUENCE,...", as Publish writes it; anything else holds nothing.
      for (const char* p = text; *p;) {
        char* end = nullptr;
        const unsigned long site = std::strtoul(p, &end, 10);
        if (*end != ':') break;
        const unsigned long long sequence = std::strtoull(end + 1, &end, 10);
        if (site < static_cast<unsigned long>(kSensorSiteCount)) held[site] = sequence;
        if (*end != ',') break;
        p = end + 1;
      }
    }
    natsMsg_Destroy(msg);
    return held;
  }

  Result<std::vector<wire::SampleBatch>> BatchesOfRun(uint64_t run_id) override {
    // Read up to the subject's newest message, through an ordered consumer of its own.
    natsMsg* msg = nullptr;
    jsErrCode code = static_cast<jsErrCode>(0);
    natsStatus s = js_GetLastMsg(&msg, owner_.js_, kStream, subject_.c_str(), nullptr, &code);
    if (s != NATS_OK) {
      if (code == JSNoMessageFoundErr) return std::vector<wire::SampleBatch>{};
      return Error{"JetStream: cannot read the last message of " + subject_ + ": " + NatsWhy(s)};
    }
    const uint64_t end = natsMsg_GetSequence(msg);
    natsMsg_Destroy(msg);
    jsSubOptions options;
    jsSubOptions_Init(&options);
    options.Stream = kStream;
    options.Ordered = true;
    natsSubscription* sub = nullptr;
    s = js_SubscribeSync(&sub, owner_.js_, subject_.c_str(), nullptr, &options, &code);
    std::vector<wire::SampleBatch> batches;
    std::string bad;
    for (uint64_t at = 0; s == NATS_OK && at < end;) {
      s = natsSubscription_NextMsg(&msg, sub, Millis(owner_.options_.publish_timeout_seconds));
      if (s != NATS_OK) break;
      jsMsgMetaData* meta = nullptr;
      if (natsMsg_GetMetaData(&meta, msg) == NATS_OK) {
        at = meta->Sequence.Stream;
        jsMsgMetaData_Destroy(meta);
      } else {
        at = end;  // not a stream's message: nothing more to read
      }
      const char* run = nullptr;
      if (natsMsgHeader_Get(msg, kRunHeader, &run) == NATS_OK &&
          std::strtoull(run, nullptr, 10) == run_id) {
        if (!batches.emplace_back().ParseFromArray(natsMsg_GetData(msg),
                                                   natsMsg_GetDataLength(msg))) {
          batches.pop_back();
          if (bad.empty()) bad = "message " + std::to_string(at) + " is not a sample batch";
        }
      }
      natsMsg_Destroy(msg);
    }
    natsSubscription_Destroy(sub);
    if (s != NATS_OK) return Error{"JetStream: cannot read " + subject_ + ": " + NatsWhy(s)};
    if (!bad.empty()) return Error{"JetStream: " + subject_ + ": " + bad};
    return batches;
  }

  // JetStream's answer to publish NUMBER: held, or WHY not. The owner's
  // mutex is held, unless TAKE_LOCK.
  void Acknowledged(uint64_t number, const std::string& why, bool take_lock = false) {
    std::unique_lock guard(owner_.mutex_, std::defer_lock);
    if (take_lock) guard.lock();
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
  const std::string session_id_, subject_;
  const std::function<void()> changed_;
  std::string data_;  // the publishing thread's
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
      std::lock_guard lock(self->mutex_);
      auto it = self->by_subject_.find(natsMsg_GetSubject(msg));
      if (it != self->by_subject_.end()) {
        std::string why;
        if (error) {
          why = "the stream did not take a batch of " + it->second->subject() + ": " +
                (error->ErrText ? error->ErrText : natsStatus_GetText(error->Err));
        }
        it->second->Acknowledged(std::strtoull(number, nullptr, 10), why);
      }
    }
    natsMsg_Destroy(msg);
  }
};

std::string JetStreamSamples::Subject(const std::string& session_id) {
  std::string subject = "pw.samples." + session_id;
  for (size_t i = sizeof "pw.samples." - 1; i < subject.size(); ++i) {
    if (subject[i] == '.') subject[i] = '~';
  }
  return subject;
}

Result<std::unique_ptr<JetStreamSamples>> JetStreamSamples::Create(
    NatsConnection& connection, const JetStreamOptions& options) {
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
    s = js_UpdateStream(&info, self->js_, &config, nullptr, &code);
  }
  jsStreamInfo_Destroy(info);
  if (s != NATS_OK) {
    return Error{"NATS at " + urls + ": cannot make stream " + kStream + " (" +
                 std::to_string(options.replicas) + " replicas): " + NatsWhy(s)};
  }
  return self;
}

JetStreamSamples::~JetStreamSamples() {
  jsCtx_Destroy(js_);
}

Result<std::unique_ptr<SampleReplica>> JetStreamSamples::Open(const std::string& session_id,
                                                              std::function<void()> changed) {
  std::lock_guard lock(mutex_);
  if (by_subject_.count(Subject(session_id))) {
    return Error{"JetStream: session " + session_id + " is replicated already"};
  }
  auto replica = std::make_unique<Replica>(*this, session_id, std::move(changed));
  by_subject_.emplace(replica->subject(), replica.get());
  return std::unique_ptr<SampleReplica>(std::move(replica));
}

}  // namespace posewatch
