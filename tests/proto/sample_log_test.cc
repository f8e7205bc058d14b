#include "proto/sample_log.h"

#include <fstream>

#include <gtest/gtest.h>

#include "common/util/file_io.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

wire::SampleBatch Batch(int site, int first, int count) {
  wire::SampleBatch b;
  for (int i = 0; i < count; ++i) {
    wire::SensorSample* s = b.add_samples();
    s->set_site(site);
    s->set_sequence(first + i);
    s->mutable_accel()->set_y(9.8f);
  }
  return b;
}

TEST(SampleLog, WritesAndReadsBack) {
  testing::ScratchDir dir;
  const auto path = dir.path() / "a.pwlog";
  SampleLogWriter w;
  ASSERT_TRUE(w.Open(path, true).ok());
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(w.Append(Batch(1, 1 + 3 * i, 3)).ok());
  w.Close();
  Result<SampleLog> log = ReadSampleLog(path);
  ASSERT_TRUE(log.ok()) << log.error().message;
  ASSERT_EQ(log->batches.size(), 5u);
  EXPECT_FALSE(log->torn_tail);
  EXPECT_EQ(log->batches[4].samples(2).sequence(), 15u);
}

// A log of two records whose last was cut short by a crash mid-record.
void WriteTornLog(const std::filesystem::path& path) {
  {
    SampleLogWriter w;
    ASSERT_TRUE(w.Open(path, true).ok());
    ASSERT_TRUE(w.Append(Batch(0, 1, 2)).ok());
    ASSERT_TRUE(w.Append(Batch(0, 3, 2)).ok());
  }
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 3);
}

TEST(SampleLog, TornTailIsReportedAndOverwrittenOnAppend) {
  testing::ScratchDir dir;
  const auto path = dir.path() / "a.pwlog";
  ASSERT_NO_FATAL_FAILURE(WriteTornLog(path));
  Result<SampleLog> torn = ReadSampleLog(path);
  ASSERT_TRUE(torn.ok());
  EXPECT_TRUE(torn->torn_tail);
  ASSERT_EQ(torn->batches.size(), 1u);

  SampleLogWriter w;
  ASSERT_TRUE(w.Open(path, false).ok());
  ASSERT_TRUE(w.Append(Batch(0, 3, 2)).ok());
  w.Close();
  Result<SampleLog> fixed = ReadSampleLog(path);
  ASSERT_TRUE(fixed.ok());
  EXPECT_FALSE(fixed->torn_tail);
  ASSERT_EQ(fixed->batches.size(), 2u);
  EXPECT_EQ(fixed->batches[1].samples(1).sequence(), 4u);
}

// A resumed take's log is read once: appending goes on where that read
// found the last whole record.
TEST(SampleLog, ContinuedWhereItsReadEndedATornTailIsOverwritten) {
  testing::ScratchDir dir;
  const auto path = dir.path() / "a.pwlog";
  ASSERT_NO_FATAL_FAILURE(WriteTornLog(path));
  Result<SampleLog> torn = ReadSampleLog(path);
  ASSERT_TRUE(torn.ok());
  SampleLogWriter w;
  ASSERT_TRUE(w.Continue(path, torn->good_bytes, torn->file_bytes).ok());
  ASSERT_TRUE(w.Append(Batch(0, 3, 2)).ok());
  w.Close();
  Result<SampleLog> fixed = ReadSampleLog(path);
  ASSERT_TRUE(fixed.ok()) << fixed.error().message;
  EXPECT_FALSE(fixed->torn_tail);
  ASSERT_EQ(fixed->batches.size(), 2u);
  EXPECT_EQ(fixed->batches[1].samples(1).sequence(), 4u);
  // A log that changed since it was read is not cut back to that read.
  const Status stale = w.Continue(path, torn->good_bytes, torn->file_bytes);
  ASSERT_FALSE(stale.ok());
  EXPECT_NE(stale.error().message.find(path.string()), std::string::npos) << stale.error().message;
  EXPECT_EQ(ReadSampleLog(path)->batches.size(), 2u) << "a refused continue changed the log";
}

// A resumed take's log is read back a record at a time, as it was when it
// was resumed: what is appended since is not read back as the take's past.
TEST(SampleLog, AReaderReadsTheLogAsItWasUpToItsEnd) {
  testing::ScratchDir dir;
  const auto path = dir.path() / "a.pwlog";
  SampleLogWriter w;
  ASSERT_TRUE(w.Open(path, true).ok());
  ASSERT_TRUE(w.Append(Batch(0, 1, 2)).ok());
  ASSERT_TRUE(w.Append(Batch(0, 3, 2)).ok());
  const size_t then = w.bytes();
  ASSERT_TRUE(w.Append(Batch(0, 5, 2)).ok());
  w.Close();
  SampleLogReader r;
  ASSERT_TRUE(r.Open(path, then).ok());
  wire::SampleBatch b;
  uint64_t last = 0;
  for (Result<bool> more = r.Next(&b); more.ok() && *more; more = r.Next(&b))
    last = b.samples(1).sequence();
  EXPECT_EQ(last, 4u);
  EXPECT_FALSE(r.torn_tail());
  EXPECT_EQ(r.good_bytes(), then);
  ASSERT_TRUE(r.Open(path).ok());
  int records = 0;
  for (Result<bool> more = r.Next(&b); more.ok() && *more; more = r.Next(&b)) ++records;
  EXPECT_EQ(records, 3);
}

TEST(SampleLog, ForeignAndOtherVersionFilesAreErrors) {
  testing::ScratchDir dir;
  ASSERT_TRUE(WriteFileAtomically(dir.path() / "x", "HIERARCHY\nROOT").ok());
  Result<SampleLog> foreign = ReadSampleLog(dir.path() / "x");
  ASSERT_FALSE(foreign.ok());
  EXPECT_NE(foreign.error().message.find("bad magic"), std::string::npos);
  std::string v2(kSampleLogMagic, 8);
  v2 += std::string("\0\0\0\2", 4);
  ASSERT_TRUE(WriteFileAtomically(dir.path() / "v2", v2).ok());
  Result<SampleLog> other = ReadSampleLog(dir.path() / "v2");
  ASSERT_FALSE(other.ok());
  EXPECT_NE(other.error().message.find("version"), std::string::npos);
  // Appending to a foreign file is refused rather than corrupting it.
  SampleLogWriter w;
  EXPECT_FALSE(w.Open(dir.path() / "x", false).ok());
}

TEST(SampleLog, CorruptRecordNamesItsOffset) {
  testing::ScratchDir dir;
  const auto path = dir.path() / "a.pwlog";
  {
    SampleLogWriter w;
    ASSERT_TRUE(w.Open(path, true).ok());
    ASSERT_TRUE(w.Append(Batch(0, 1, 2)).ok());
  }
  Result<std::string> bytes = ReadFile(path);
  ASSERT_TRUE(bytes.ok());
  std::string bad = *bytes;
  bad += std::string("\0\0\0\2\xFF\xFF", 6);
  bad += bytes->substr(12);  // a good record after it (the first one, past the 12-byte header)
  ASSERT_TRUE(WriteFileAtomically(path, bad).ok());
  Result<SampleLog> log = ReadSampleLog(path);
  ASSERT_FALSE(log.ok());
  EXPECT_NE(log.error().message.find("corrupt record at byte " + std::to_string(bytes->size())),
            std::string::npos)
      << log.error().message;
  // A reader that met it reads nothing more, not even the good record after
  // it: past an error, the file is not known to be read where a record starts.
  SampleLogReader r;
  ASSERT_TRUE(r.Open(path).ok());
  wire::SampleBatch b;
  EXPECT_TRUE(r.Next(&b).ok());
  EXPECT_FALSE(r.Next(&b).ok());
  Result<bool> after = r.Next(&b);
  ASSERT_FALSE(after.ok());
  EXPECT_NE(after.error().message.find("not read past its error"), std::string::npos)
      << after.error().message;
}

TEST(SampleLog, FullDiskIsAnErrorNotACorruptFile) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  SampleLogWriter w;
  Status s = w.Open("/dev/full", true);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("No space left"), std::string::npos) << s.error().message;
}

}  // namespace
}  // namespace posewatch
