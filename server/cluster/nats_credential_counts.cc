#include "server/cluster/nats_credential_counts.h"

#include <nats/nats.h>

#include <charconv>
#include <mutex>
#include <string_view>

#include "common/util/log_text.h"
#include "common/util/steady_seconds.h"

namespace posewatch {
namespace {

// What one server may say. A server holds at most 16 connections of a
// credential, so a count beyond a thousand is one gone wrong; the body fits
// NATS's default largest message (1 MiB).
constexpr size_t kMaxId = 64, kMaxLines = 40'000, kMaxBody = 1'000'000;
constexpr uint32_t kMaxCount = 1'000;
constexpr size_t kMaxServers = 256;  // more names than a clinic has servers: one gone wrong

// BODY's counts, or why it is none: a line "ID COUNT" per credential.
Result<std::map<std::string, uint32_t>> ParseCounts(std::string_view body) {
  std::map<std::string, uint32_t> counts;
  if (body.size() > kMaxBody) return Error{std::to_string(body.size()) + " bytes"};
  size_t line = 0;
  while (!body.empty()) {
    const size_t end = body.find('\n');
    std::string_view l = body.substr(0, end);
    body = end == std::string_view::npos ? std::string_view() : body.substr(end + 1);
    if (++line > kMaxLines) return Error{"more than " + std::to_string(kMaxLines) + " lines"};
    const size_t space = l.find(' ');
    const std::string_view id = l.substr(0, space);
    const std::string_view count = space == std::string_view::npos ? "" : l.substr(space + 1);
    uint32_t n = 0;
    auto [rest, ec] = std::from_chars(count.data(), count.data() + count.size(), n);
    if (!IsIdentifier(id, kMaxId) || ec != std::errc() || rest != count.data() + count.size() ||
        count.empty() || n > kMaxCount || !counts.emplace(id, n).second) {
      return Error{"line " + std::to_string(line) + " is not 'ID COUNT' (" +
                   LogText(std::string(l), 80) + ")"};
    }
  }
  return counts;
}

}  // namespace

struct NatsCredentialCounts::Heard {
  std::string name;
  Logger log;
  std::mutex mutex;
  struct Said {
    std::map<std::string, uint32_t> open;
    double at_s = 0;  // SteadySeconds()
  };
  std::map<std::string, Said> servers;  // by name
  uint64_t refused = 0;

  // Under the mutex: servers not heard from lately are forgotten.
  void Forget(double now) {
    std::erase_if(servers, [now](const auto& s) { return now - s.second.at_s > kForgetSeconds; });
  }
  // Under the mutex. The first of each thousand: a publisher gone wrong does not fill the log.
  void Refuse(const std::string& from, const std::string& why) {
    if (refused++ % 1000 != 0) return;
    log(std::string("NATS: a message on ") + kSubject + " from " +
        LogText(from.empty() ? "no server" : from, 64) + " refused: " + why);
  }
};

Result<std::unique_ptr<NatsCredentialCounts>> NatsCredentialCounts::Create(
    NatsConnection& connection, std::string name, Logger log) {
  // Refused by every other server, it would turn the count off unsaid.
  if (name.empty() || name.size() > kMaxServerName) {
    return Error{"--nats-name: '" + LogText(name, 64) + "' must be 1-" +
                 std::to_string(kMaxServerName) + " bytes"};
  }
  auto heard = std::make_shared<Heard>();
  heard->name = std::move(name);
  heard->log = std::move(log);
  Result<natsSubscription*> sub = SubscribeHeld(connection.get(), kSubject, &OnMessage, heard);
  if (!sub) return sub.error();
  std::unique_ptr<NatsCredentialCounts> counts(new NatsCredentialCounts(connection, heard));
  counts->subscription_ = *sub;
  return counts;
}

NatsCredentialCounts::~NatsCredentialCounts() {
  natsSubscription_Unsubscribe(subscription_);
  natsSubscription_Destroy(subscription_);
}

void NatsCredentialCounts::OnMessage(natsConnection*, natsSubscription*, natsMsg* msg,
                                     void* closure) {
  Heard& heard = HeldBy<Heard>(closure);
  const std::string from = ServerOf(msg);
  if (!from.empty() && from == heard.name) return natsMsg_Destroy(msg);  // its own
  Result<std::map<std::string, uint32_t>> counts =
      from.empty()
          ? Result<std::map<std::string, uint32_t>>(Error{"no server name"})
          : ParseCounts(std::string_view(natsMsg_GetData(msg), natsMsg_GetDataLength(msg)));
  natsMsg_Destroy(msg);
  const double now = SteadySeconds();
  std::lock_guard lock(heard.mutex);
  if (!counts) return heard.Refuse(from, counts.error().message);
  heard.Forget(now);
  if (heard.servers.size() >= kMaxServers && !heard.servers.count(from)) {
    return heard.Refuse(from, std::to_string(kMaxServers) + " other servers counted already");
  }
  heard.servers[from] = {std::move(*counts), now};
}

void NatsCredentialCounts::Share(const std::map<std::string, uint32_t>& open) {
  std::string body;
  size_t lines = 0;
  for (const auto& [id, n] : open) {
    // The others would refuse it all: they count fewer instead.
    std::string line = id + " " + std::to_string(n) + "\n";
    if (++lines > kMaxLines || body.size() + line.size() > kMaxBody) break;
    body += line;
  }
  Status s = PublishWith(connection_.get(), kSubject, body, {{kServerHeader, heard_->name}});
  if (!s && unsent_.fetch_add(1) % 1000 == 0) heard_->log(s.error().message);
}

uint32_t NatsCredentialCounts::Elsewhere(const std::string& credential) {
  std::lock_guard lock(heard_->mutex);
  heard_->Forget(SteadySeconds());
  uint32_t n = 0;
  for (const auto& [name, said] : heard_->servers) {
    if (auto c = said.open.find(credential); c != said.open.end()) n += c->second;
  }
  return n;
}

uint64_t NatsCredentialCounts::refused() const {
  std::lock_guard lock(heard_->mutex);
  return heard_->refused;
}

}  // namespace posewatch
