#include "proto/client_token.h"

#include <sys/stat.h>

#include <cstdlib>

#include "common/util/file_io.h"

namespace posewatch {
namespace {

Result<std::string> Checked(std::string token, const std::string& where) {
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r')) token.pop_back();
  if (token.empty()) return Error{where + ": no token"};
  if (token.size() > 128) return Error{where + ": longer than a token (128 bytes)"};
  for (char c : token) {
    if (c <= ' ' || c > '~') return Error{where + ": a token has no spaces or control characters"};
  }
  return token;
}

}  // namespace

Result<std::string> ReadClientToken(const std::filesystem::path& file) {
  if (file.empty()) {
    const char* env = std::getenv(kTokenEnvironment);
    if (!env) {
      return Error{std::string("no token: give --token-file FILE or set ") + kTokenEnvironment};
    }
    return Checked(env, kTokenEnvironment);
  }
  struct stat st {};
  if (::stat(file.c_str(), &st) == 0 && (st.st_mode & (S_IRWXG | S_IRWXO))) {
    return Error{file.string() + ": the token file is open to others; fix it with: chmod 600 " +
                 file.string()};
  }
  Result<std::string> text = ReadFile(file);
  if (!text) return text.error();
  return Checked(text->substr(0, text->find('\n')), file.string());
}

}  // namespace posewatch
