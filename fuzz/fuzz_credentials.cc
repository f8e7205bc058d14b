// The credentials file the server loads (and reloads on SIGHUP), and a
// token checked against whatever it holds.
#include <cstddef>
#include <cstdint>

#include "server/net/credentials.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  posewatch::Result<posewatch::Credentials> c = posewatch::Credentials::Parse(text, "fuzz.toml");
  if (!c) return 0;
  (void)c->Serialize();
  for (const posewatch::Credential& cr : c->all()) {
    (void)c->Authenticate(cr.id + "." + std::string(64, '0'), "ward-3",
                          posewatch::wire::ROLE_VIEWER);
  }
  (void)c->Authenticate(text.substr(0, 90), "ward-3", posewatch::wire::ROLE_CAPTURE);
  return 0;
}
