#pragma once
// Who may connect, and as what: one credential per capture device and per
// person, each with a name, a role and the sessions (patients) it covers.
//   capture  a capture node; sends the samples of exactly one session
//   clinic   clinic staff; view, and acknowledge or close alerts, under
//            the credential's name; sessions may be ["*"] (every patient)
//   family   a relative; view their patient's live session and history
// A token is ID.SECRET (16 and 64 hex digits). Only a keyed BLAKE2b hash of
// the secret is kept (libsodium's crypto_generichash, a random salt per
// credential as the key), compared in constant time: the tokens are random,
// so a slow password hash would buy nothing and cost every hello.
//
// The file is TOML, written by `posewatch-server credentials`:
//   format = 1
//   [[credential]]
//   id = "3f9a2b1c0d4e5f60"
//   name = "Anna Berg"
//   role = "clinic"
//   sessions = ["*"]
//   hash = "blake2b:SALT:DIGEST"
//   created = "2026-12-15T19:00:00Z"
//   revoked = false

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "common/util/result.h"
#include "proto/posewatch.pb.h"

namespace posewatch {

enum class CredentialRole { kCapture, kClinic, kFamily };
std::string_view RoleName(CredentialRole role);
Result<CredentialRole> ParseRole(std::string_view name);

struct Credential {
  std::string id, name;
  CredentialRole role = CredentialRole::kFamily;
  std::vector<std::string> sessions;  // "*": every session
  std::string hash;
  std::string created;
  bool revoked = false;

  bool Covers(const std::string& session) const;
  // The connection role this credential may take: capture nodes capture,
  // people view.
  wire::Role connection_role() const {
    return role == CredentialRole::kCapture ? wire::ROLE_CAPTURE : wire::ROLE_VIEWER;
  }
};

class Credentials {
 public:
  static constexpr int kFormat = 1;
  static constexpr size_t kMaxTokenBytes = 128;

  // Reads FILE; refuses one that the group or others may read.
  static Result<Credentials> Load(const std::filesystem::path& file);
  // An error names the file, the line where one is known, and the key.
  static Result<Credentials> Parse(std::string_view text, const std::string& name);
  std::string Serialize() const;
  // Writes FILE atomically, readable by its owner only.
  Status Save(const std::filesystem::path& file) const;

  // A new credential; returns its token, which is not kept anywhere.
  Result<std::string> Add(const std::string& name, CredentialRole role,
                          const std::vector<std::string>& sessions);
  Status Revoke(const std::string& id);

  // The credential TOKEN stands for, if it may open SESSION as ROLE (and
  // SESSION is a patient's: some capture credential covers it); else an
  // error saying why, for the server's log (peers all get the same answer).
  // Takes as long for an unknown id as for a wrong secret.
  Result<const Credential*> Authenticate(std::string_view token, const std::string& session,
                                         wire::Role role) const;
  const Credential* Find(const std::string& id) const;
  const std::vector<Credential>& all() const { return credentials_; }

 private:
  std::vector<Credential> credentials_;
};

}  // namespace posewatch
