#include "common/util/utc_time.h"

#include <gtest/gtest.h>

namespace posewatch {
namespace {

TEST(FormatUtc, FormatsAndSaysSoWhenATimeIsNoTime) {
  EXPECT_EQ(FormatUtc(0, "%Y-%m-%d"), "1970-01-01");
  EXPECT_EQ(FormatUtc(1765800000, "%Y%m%dT%H%M%SZ"), "20251215T120000Z");
  // Far beyond any calendar gmtime can give (a value from the network).
  EXPECT_EQ(FormatUtc(static_cast<std::time_t>(9'000'000'000'000'000'000), "%Y-%m-%d"), "?");
  EXPECT_EQ(FormatUtc(0, ""), "?");
}

}  // namespace
}  // namespace posewatch
