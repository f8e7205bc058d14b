#include "server/net/credentials.h"

#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <sstream>

#include "common/util/file_io.h"
#include "common/util/log_text.h"
#include "common/util/toml_text.h"
#include "common/util/utc_time.h"

namespace posewatch {
namespace {

constexpr size_t kIdBytes = 8, kSecretBytes = 32, kSaltBytes = 16, kDigestBytes = 32;

bool SodiumReady() {
  static const bool ready = sodium_init() >= 0;
  return ready;
}

std::string Hex(const unsigned char* data, size_t n) {
  std::string out(2 * n + 1, '\0');
  sodium_bin2hex(out.data(), out.size(), data, n);
  out.pop_back();
  return out;
}

// Exactly N bytes from 2N hex digits.
bool FromHex(std::string_view hex, unsigned char* out, size_t n) {
  size_t len = 0;
  return hex.size() == 2 * n &&
         sodium_hex2bin(out, n, hex.data(), hex.size(), nullptr, &len, nullptr) == 0 && len == n;
}

void Digest(const unsigned char* secret, const unsigned char* salt, unsigned char* out) {
  crypto_generichash(out, kDigestBytes, secret, kSecretBytes, salt, kSaltBytes);
}

}  // namespace

std::string_view RoleName(CredentialRole role) {
  switch (role) {
    case CredentialRole::kCapture:
      return "capture";
    case CredentialRole::kClinic:
      return "clinic";
    case CredentialRole::kFamily:
      return "family";
  }
  return "?";
}

Result<CredentialRole> ParseRole(std::string_view name) {
  for (CredentialRole r :
       {CredentialRole::kCapture, CredentialRole::kClinic, CredentialRole::kFamily}) {
    if (RoleName(r) == name) return r;
  }
  return Error{"unknown role '" + LogText(name) + "' (known: capture, clinic, family)"};
}

bool Credential::Covers(const std::string& session) const {
  return std::any_of(sessions.begin(), sessions.end(),
                     [&](const std::string& s) { return s == session || s == "*"; });
}

Result<Credentials> Credentials::Load(const std::filesystem::path& file) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) return Error{file.string() + ": cannot read the credentials"};
  if (st.st_mode & (S_IRWXG | S_IRWXO)) {
    char mode[8];
    std::snprintf(mode, sizeof(mode), "%04o", st.st_mode & 07777);
    return Error{file.string() + ": the credentials file is open to others (mode " + mode +
                 "); fix it with: chmod 600 " + file.string()};
  }
  Result<std::string> text = ReadFile(file);
  if (!text) return text.error();
  return Parse(*text, file.string());
}

Result<Credentials> Credentials::Parse(std::string_view text, const std::string& name) {
  if (!SodiumReady()) return Error{"libsodium could not be initialised"};
  Result<toml::table> parsed = ParseToml(text, name);
  if (!parsed) return parsed.error();
  toml::table& t = *parsed;
  if (t["format"].value<int64_t>() != kFormat) {
    return Error{name + ": format must be " + std::to_string(kFormat)};
  }
  Credentials out;
  const toml::array* list = t["credential"].as_array();
  if (t.contains("credential") && !list)
    return Error{name + ": 'credential' must be [[credential]] tables"};
  for (size_t i = 0; list && i < list->size(); ++i) {
    const toml::table* c = (*list)[i].as_table();
    const int line = (*list)[i].source().begin.line;
    const std::string where =
        name + ":" + std::to_string(line) + ": credential " + std::to_string(i + 1);
    if (!c) return Error{where + ": not a table"};
    auto text_of = [&](const char* key, std::string* value) -> Status {
      const std::optional<std::string> v = (*c)[key].value<std::string>();
      if (!v) return Error{where + ": '" + key + "' missing or not a string"};
      *value = *v;
      return {};
    };
    Credential cr;
    std::string role;
    for (auto [key, value] : {std::pair{"id", &cr.id},
                              {"name", &cr.name},
                              {"role", &role},
                              {"hash", &cr.hash},
                              {"created", &cr.created}}) {
      if (Status s = text_of(key, value); !s) return s.error();
    }
    unsigned char id[kIdBytes], salt[kSaltBytes], digest[kDigestBytes];
    if (!FromHex(cr.id, id, kIdBytes)) return Error{where + ": 'id' must be 16 hex digits"};
    if (cr.name.empty() || cr.name.size() > 128 || LogText(cr.name, 128) != cr.name) {
      return Error{where + ": 'name' must be 1-128 printable characters"};
    }
    Result<CredentialRole> r = ParseRole(role);
    if (!r) return Error{where + ": 'role': " + r.error().message};
    cr.role = *r;
    const std::string_view h = cr.hash;
    if (h.substr(0, 8) != "blake2b:" || h.size() != 8 + 2 * kSaltBytes + 1 + 2 * kDigestBytes ||
        h[8 + 2 * kSaltBytes] != ':' || !FromHex(h.substr(8, 2 * kSaltBytes), salt, kSaltBytes) ||
        !FromHex(h.substr(9 + 2 * kSaltBytes), digest, kDigestBytes)) {
      return Error{where + ": 'hash' must be blake2b:SALT:DIGEST (32 and 64 hex digits)"};
    }
    const toml::array* sessions = (*c)["sessions"].as_array();
    if (!sessions || sessions->empty())
      return Error{where + ": 'sessions' must be a list of sessions"};
    for (const toml::node& n : *sessions) {
      const std::optional<std::string> s = n.value<std::string>();
      if (!s || (*s != "*" && !IsIdentifier(*s))) {
        return Error{where +
                     ": 'sessions': each is a session id (letters, digits, . _ -) or \"*\""};
      }
      cr.sessions.push_back(*s);
    }
    if (cr.role == CredentialRole::kCapture && (cr.sessions.size() != 1 || cr.sessions[0] == "*")) {
      return Error{where + ": a capture credential sends the samples of exactly one session"};
    }
    if (cr.role == CredentialRole::kFamily &&
        std::find(cr.sessions.begin(), cr.sessions.end(), "*") != cr.sessions.end()) {
      return Error{where + ": a family credential names its sessions (\"*\" is for clinic staff)"};
    }
    const toml::node* revoked = c->get("revoked");
    if (revoked && !revoked->is_boolean())
      return Error{where + ": 'revoked' must be true or false"};
    cr.revoked = revoked && revoked->as_boolean()->get();
    if (out.Find(cr.id)) return Error{where + ": id " + cr.id + " listed twice"};
    out.credentials_.push_back(std::move(cr));
  }
  return out;
}

std::string Credentials::Serialize() const {
  std::ostringstream out;
  out << "# posewatch credentials: edit with `posewatch-server credentials add|list|revoke`,\n"
         "# then `systemctl reload posewatch-server` (SIGHUP). Tokens are not stored, only "
         "hashes.\n"
      << "format = " << kFormat << "\n";
  for (const Credential& c : credentials_) {
    toml::array sessions;
    for (const std::string& s : c.sessions) sessions.push_back(s);
    toml::table t{{"id", c.id},           {"name", c.name}, {"role", std::string(RoleName(c.role))},
                  {"sessions", sessions}, {"hash", c.hash}, {"created", c.created},
                  {"revoked", c.revoked}};
    out << "\n[[credential]]\n" << t << "\n";
  }
  return out.str();
}

Status Credentials::Save(const std::filesystem::path& file) const {
  // The file keeps its owner: `sudo posewatch-server credentials revoke` must
  // leave it readable by the service's user, or the revocation never loads.
  struct stat before {};
  const bool existed = ::stat(file.c_str(), &before) == 0;
  if (Status s = WriteFileAtomically(file, Serialize(), 0600); !s) return s;
  std::error_code ec;
  std::filesystem::permissions(
      file, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write, ec);
  if (ec) return Error{file.string() + ": cannot restrict to its owner: " + ec.message()};
  if (existed && (before.st_uid != ::geteuid() || before.st_gid != ::getegid()) &&
      ::chown(file.c_str(), before.st_uid, before.st_gid) != 0) {
    return Error{file.string() + ": cannot give it back to its owner (uid " +
                 std::to_string(before.st_uid) + "): " + std::strerror(errno)};
  }
  return {};
}

Result<std::string> Credentials::Add(const std::string& name, CredentialRole role,
                                     const std::vector<std::string>& sessions) {
  if (!SodiumReady()) return Error{"libsodium could not be initialised"};
  unsigned char id[kIdBytes], secret[kSecretBytes], salt[kSaltBytes], digest[kDigestBytes];
  do {
    randombytes_buf(id, sizeof(id));
  } while (Find(Hex(id, sizeof(id))));
  randombytes_buf(secret, sizeof(secret));
  randombytes_buf(salt, sizeof(salt));
  Digest(secret, salt, digest);
  Credential c;
  c.id = Hex(id, sizeof(id));
  c.name = name;
  c.role = role;
  c.sessions = sessions;
  c.hash = "blake2b:" + Hex(salt, sizeof(salt)) + ":" + Hex(digest, sizeof(digest));
  c.created = FormatUtc(std::time(nullptr), "%Y-%m-%dT%H:%M:%SZ");
  // The same checks as a file read back: a credential added is one that loads.
  Credentials check = *this;
  check.credentials_.push_back(c);
  if (Result<Credentials> back = Parse(check.Serialize(), "the new credential"); !back) {
    return back.error();
  }
  credentials_.push_back(std::move(c));
  const std::string token = credentials_.back().id + "." + Hex(secret, sizeof(secret));
  sodium_memzero(secret, sizeof(secret));
  return token;
}

Status Credentials::Revoke(const std::string& id) {
  for (Credential& c : credentials_) {
    if (c.id == id) {
      c.revoked = true;
      return {};
    }
  }
  return Error{"no credential " + LogText(id)};
}

const Credential* Credentials::Find(const std::string& id) const {
  for (const Credential& c : credentials_) {
    if (c.id == id) return &c;
  }
  return nullptr;
}

Result<const Credential*> Credentials::Authenticate(std::string_view token,
                                                    const std::string& session,
                                                    wire::Role role) const {
  if (!SodiumReady()) return Error{"libsodium could not be initialised"};
  unsigned char secret[kSecretBytes] = {}, salt[kSaltBytes] = {}, want[kDigestBytes] = {},
                got[kDigestBytes];
  const size_t dot = token.find('.');
  const bool shaped = token.size() <= kMaxTokenBytes && dot == 2 * kIdBytes &&
                      FromHex(token.substr(dot + 1), secret, kSecretBytes);
  const Credential* c = shaped ? Find(std::string(token.substr(0, dot))) : nullptr;
  if (c) {
    const std::string_view h = c->hash;
    FromHex(h.substr(8, 2 * kSaltBytes), salt, kSaltBytes);
    FromHex(h.substr(9 + 2 * kSaltBytes), want, kDigestBytes);
  }
  // Hashed either way, so an unknown id takes as long as a wrong secret.
  Digest(secret, salt, got);
  const bool match = sodium_memcmp(got, want, kDigestBytes) == 0;
  sodium_memzero(secret, sizeof(secret));
  if (!shaped) return Error{"a token that is not ID.SECRET"};
  if (!c) return Error{"unknown credential " + LogText(token.substr(0, dot), 16)};
  if (!match) return Error{"wrong secret for credential " + c->id};
  if (c->revoked) return Error{"credential " + c->id + " (" + c->name + ") is revoked"};
  if (!c->Covers(session)) {
    return Error{"credential " + c->id + " (" + c->name + ") does not cover session " + session};
  }
  // A patient is a session some capture device sends: a clinic "*" cannot
  // open sessions that no one wears sensors for (each would cost a session).
  const bool patient =
      std::any_of(credentials_.begin(), credentials_.end(), [&](const Credential& d) {
        return d.role == CredentialRole::kCapture && !d.revoked && d.Covers(session);
      });
  if (!patient) return Error{"no capture device is registered for session " + session};
  if (c->connection_role() != role) {
    return Error{"credential " + c->id + " (" + c->name + ") is a " +
                 std::string(RoleName(c->role)) + " credential"};
  }
  return c;
}

}  // namespace posewatch
