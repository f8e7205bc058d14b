#include "server/net/access_tokens.h"

#include <gtest/gtest.h>

namespace posewatch {
namespace {

TEST(AccessTokens, ParsesSessionsAndComments) {
  Result<AccessTokens> t = AccessTokens::Parse(
      "# clinic sessions\nward-3 abc123   # Mrs Smith\n\n  bed-12\tzz9\n", "tokens.txt");
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_EQ(t->size(), 2u);
  EXPECT_TRUE(t->Knows("ward-3"));
  EXPECT_TRUE(t->Accepts("ward-3", "abc123"));
  EXPECT_FALSE(t->Accepts("ward-3", "abc12"));
  EXPECT_FALSE(t->Accepts("ward-3", "abc1234"));
  EXPECT_FALSE(t->Accepts("ward-3", "zz9"));
  EXPECT_TRUE(t->Accepts("bed-12", "zz9"));
  EXPECT_FALSE(t->Knows("bed-13"));
}

TEST(AccessTokens, ErrorsNameTheLine) {
  auto err = [](std::string_view text) {
    Result<AccessTokens> t = AccessTokens::Parse(text, "tokens.txt");
    return t.ok() ? std::string() : t.error().message;
  };
  EXPECT_EQ(err("a 1\nb\n"), "tokens.txt:2: session 'b' has no token");
  EXPECT_EQ(err("a 1 2\n"), "tokens.txt:1: expected SESSION_ID TOKEN, found more");
  EXPECT_EQ(err("a 1\n# x\na 2\n"), "tokens.txt:3: session 'a' listed twice");
  EXPECT_EQ(err("# nothing\n"), "tokens.txt: no sessions");
}

}  // namespace
}  // namespace posewatch
