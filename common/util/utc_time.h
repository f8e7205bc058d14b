#pragma once
// Times as text, in UTC: one place for the strftime formats of folders,
// history days, credentials and listings.

#include <ctime>
#include <string>

namespace posewatch {

// SECONDS since the epoch in strftime's FORMAT; "?" for a time gmtime
// cannot break down (a value from a file or the network can be anything).
std::string FormatUtc(std::time_t seconds, const char* format);

}  // namespace posewatch
