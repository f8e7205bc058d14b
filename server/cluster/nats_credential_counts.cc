#include "server/cluster/nats_credential_counts.h"

#include <nats/nats.h>

#include <cctype>
#include <charconv>
#include <mutex>
#include <optional>
#include <string_view>

#include "common/util/log_text.h"
#include "common/util/steady_seconds.h"

namespace posewatch {
namespace {

constexpr const char* kServerHeader = "pw-server";
constexpr size_t kMaxName = 128, kMaxId = 64, kMaxLines = 4096, kMaxBody = 64 << 10;
constexpr uint32_t kMaxCount = 1'000'000;
constexpr size_t kMaxServers = 256;  // more names than a clinic has servers: one gone wrong

bool IsId(std::string_view id) {
  if (id.empty() || id.size() > kMaxId) return false;
  for (char c : id) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.')
      return false;
  }
  return true;
}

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
    if (!IsId(id) || ec != std::errc() || rest != count.data() + count.size() || count.empty() ||
        n > kMaxCount || !counts.emplace(id, n).second) {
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
};

Result<std::unique_ptr<NatsCredentialCounts>> NatsCredentialCounts::Create(
    NatsConnection& connection, std::string name, Logger log) {
  auto heard = std::make_shared<Heard>();
  heard->name = std::move(name);
  heard->log = std::move(log);
  std::unique_ptr<NatsCredentialCounts> counts(new NatsCredentialCounts(connection, heard));
  // One reference for the library, given back once it delivers no more.
  auto* held = new std::shared_ptr<Heard>(heard);
  natsStatus s = natsConnection_Subscribe(&counts->subscription_, connection.get(), kSubject,
                                          &OnMessage, held);
  if (s != NATS_OK) {
    delete held;
    return Error{std::string("NATS: cannot follow ") + kSubject + ": " + NatsWhy(s)};
  }
  s = natsSubscription_SetOnCompleteCB(counts->subscription_, &OnComplete, held);
  if (s != NATS_OK)
    return Error{std::string("NATS: cannot follow ") + kSubject + ": " + NatsWhy(s)};
  return counts;
}

NatsCredentialCounts::~NatsCredentialCounts() {
  if (!subscription_) return;
  natsSubscription_Unsubscribe(subscription_);
  natsSubscription_Destroy(subscription_);
}

void NatsCredentialCounts::OnComplete(void* closure) {
  delete static_cast<std::shared_ptr<Heard>*>(closure);
}

void NatsCredentialCounts::OnMessage(natsConnection*, natsSubscription*, natsMsg* msg,
                                     void* closure) {
  Heard& heard = **static_cast<std::shared_ptr<Heard>*>(closure);
  const char* server = nullptr;
  const bool named = natsMsgHeader_Get(msg, kServerHeader, &server) == NATS_OK && *server &&
                     std::string_view(server).size() <= kMaxName;
  if (named && heard.name == server) return natsMsg_Destroy(msg);  // its own
  Result<std::map<std::string, uint32_t>> counts =
      named ? ParseCounts(std::string_view(natsMsg_GetData(msg), natsMsg_GetDataLength(msg)))
            : Result<std::map<std::string, uint32_t>>(Error{"no server name"});
  const std::string from = named ? server : "";
  natsMsg_Destroy(msg);
  std::lock_guard lock(heard.mutex);
  if (!counts) {
    // The first of each thousand: a publisher gone wrong does not fill the log.
    if (heard.refused++ % 1000 == 0) {
      heard.log(std::string("NATS: a message on ") + kSubject + " from " +
                LogText(from.empty() ? "no server" : from, 64) +
                " refused: " + counts.error().message);
    }
    return;
  }
  if (heard.servers.size() >= kMaxServers && !heard.servers.count(from)) {
    if (heard.refused++ % 1000 == 0) {
      heard.log(std::string("NATS: a message on ") + kSubject + " from " + LogText(from, 64) +
                " refused: " + std::to_string(kMaxServers) + " other servers counted already");
    }
    return;
  }
  heard.servers[from] = {std::move(*counts), SteadySeconds()};
}

void NatsCredentialCounts::Share(const std::map<std::string, uint32_t>& open) {
  std::string body;
  for (const auto& [id, n] : open) body += id + " " + std::to_string(n) + "\n";
  natsMsg* msg = nullptr;
  natsStatus s =
      natsMsg_Create(&msg, kSubject, nullptr, body.data(), static_cast<int>(body.size()));
  if (s == NATS_OK) s = natsMsgHeader_Set(msg, kServerHeader, heard_->name.c_str());
  if (s == NATS_OK) s = natsConnection_PublishMsg(connection_.get(), msg);
  natsMsg_Destroy(msg);
  if (s != NATS_OK && unsent_.fetch_add(1) % 1000 == 0) {
    heard_->log(std::string("NATS: cannot say the credentials' connections on ") + kSubject + ": " +
                NatsWhy(s));
  }
}

uint32_t NatsCredentialCounts::Elsewhere(const std::string& credential) {
  const double now = SteadySeconds();
  std::lock_guard lock(heard_->mutex);
  uint32_t n = 0;
  for (auto it = heard_->servers.begin(); it != heard_->servers.end();) {
    if (now - it->second.at_s > kForgetSeconds) {
      it = heard_->servers.erase(it);
      continue;
    }
    if (auto c = it->second.open.find(credential); c != it->second.open.end()) n += c->second;
    ++it;
  }
  return n;
}

uint64_t NatsCredentialCounts::refused() const {
  std::lock_guard lock(heard_->mutex);
  return heard_->refused;
}

}  // namespace posewatch
