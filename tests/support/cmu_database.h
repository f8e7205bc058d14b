#pragma once
// The shared cmu-cc collection as a database at the default parameters,
// built once per test binary (about a second) and kept.

#include <gtest/gtest.h>

#include "server/database/database_cache.h"
#include "tests/support/test_paths.h"

namespace posewatch::testing {

inline const MotionDatabase& CmuDatabase() {
  static const MotionDatabase* db = [] {
    Result<OpenedDatabase> o =
        OpenDatabase({MocapDir() / "cmu-cc"}, DatabaseParams{}, SkeletonDir(), "-");
    EXPECT_TRUE(o) << o.error().message;
    return new MotionDatabase(o ? std::move(o->db) : MotionDatabase{});
  }();
  return *db;
}

}  // namespace posewatch::testing
