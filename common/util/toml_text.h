#pragma once
// TOML text parsed with toml++, its syntax errors as "NAME:LINE: what":
// Debian's toml++ reports them by exception, which stops here.

#include <string>
#include <string_view>

#include <toml++/toml.h>

#include "common/util/result.h"

namespace posewatch {

inline Result<toml::table> ParseToml(std::string_view text, const std::string& name) {
  try {
    return toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    return Error{name + ":" + std::to_string(e.source().begin.line) + ": " +
                 std::string(e.description())};
  }
}

}  // namespace posewatch
