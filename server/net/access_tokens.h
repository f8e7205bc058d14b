#pragma once
// The sessions a server serves and their access tokens: a text file with one
// `SESSION_ID TOKEN` per line; `#` starts a comment.

#include <filesystem>
#include <map>
#include <string>

#include "common/util/result.h"

namespace posewatch {

class AccessTokens {
 public:
  static Result<AccessTokens> Load(const std::filesystem::path& file);
  static Result<AccessTokens> Parse(std::string_view text, const std::string& name);

  bool Knows(const std::string& session) const { return tokens_.count(session) > 0; }
  // Compares in time independent of where the strings differ.
  bool Accepts(const std::string& session, const std::string& token) const;
  size_t size() const { return tokens_.size(); }

 private:
  std::map<std::string, std::string> tokens_;
};

}  // namespace posewatch
