#pragma once
// Text from outside (a peer's session id, a client name, a file's line) made
// safe to put in a log line: control characters and bytes that are not
// printable ASCII are written as \xNN, so nobody can forge a log line, and
// it is cut to MAX_BYTES with "..." so nobody can flood one. A backslash is
// escaped too, so a written "\x0a" cannot pass for an escaped newline.

#include <string>
#include <string_view>

namespace posewatch {

std::string LogText(std::string_view text, size_t max_bytes = 80);

// Whether TEXT is 1..MAX_BYTES of letters, digits, '.', '_' and '-': the
// shape of every identifier a peer names (sessions, credentials).
bool IsIdentifier(std::string_view text, size_t max_bytes = 64);

}  // namespace posewatch
