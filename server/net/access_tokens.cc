#include "server/net/access_tokens.h"

#include <sstream>

#include "common/util/file_io.h"

namespace posewatch {

Result<AccessTokens> AccessTokens::Load(const std::filesystem::path& file) {
  Result<std::string> text = ReadFile(file);
  if (!text) return text.error();
  return Parse(*text, file.string());
}

Result<AccessTokens> AccessTokens::Parse(std::string_view text, const std::string& name) {
  AccessTokens t;
  std::istringstream in{std::string(text)};
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (const size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream fields(line);
    std::string session, token, extra;
    if (!(fields >> session)) continue;
    const std::string where = name + ":" + std::to_string(number);
    if (!(fields >> token)) return Error{where + ": session '" + session + "' has no token"};
    if (fields >> extra) return Error{where + ": expected SESSION_ID TOKEN, found more"};
    if (!t.tokens_.emplace(session, token).second) {
      return Error{where + ": session '" + session + "' listed twice"};
    }
  }
  if (t.tokens_.empty()) return Error{name + ": no sessions"};
  return t;
}

bool AccessTokens::Accepts(const std::string& session, const std::string& token) const {
  auto it = tokens_.find(session);
  if (it == tokens_.end()) return false;
  const std::string& want = it->second;
  unsigned diff = want.size() != token.size();
  for (size_t i = 0; i < want.size(); ++i) diff |= want[i] ^ (i < token.size() ? token[i] : 0);
  return diff == 0;
}

}  // namespace posewatch
