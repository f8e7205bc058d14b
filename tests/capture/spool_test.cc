#include "capture_node/uplink/spool.h"
#include "capture_node/uplink/uplink.h"

#include <gtest/gtest.h>

#include "common/util/file_io.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

std::vector<wire::SensorSample> Samples(std::initializer_list<int> sites) {
  std::vector<wire::SensorSample> v;
  for (int s : sites) v.emplace_back().set_site(s);
  return v;
}

google::protobuf::RepeatedPtrField<wire::StreamPosition> Acked(int site, uint64_t seq) {
  google::protobuf::RepeatedPtrField<wire::StreamPosition> r;
  wire::StreamPosition* p = r.Add();
  p->set_site(site);
  p->set_sequence(seq);
  return r;
}

TEST(Spool, NumbersPerSiteAndForgetsWhatIsAcknowledged) {
  testing::ScratchDir dir;
  Result<std::unique_ptr<Spool>> spool = Spool::Open(dir.path());
  ASSERT_TRUE(spool.ok()) << spool.error().message;
  auto a = Samples({0, 4, 0, 4});
  ASSERT_TRUE((*spool)->Add(&a).ok());
  EXPECT_EQ(a[0].sequence(), 1u);
  EXPECT_EQ(a[2].sequence(), 2u);
  EXPECT_EQ(a[3].sequence(), 2u);
  Result<size_t> dropped = (*spool)->Acknowledge(Acked(0, 1));
  ASSERT_TRUE(dropped.ok());
  EXPECT_EQ(*dropped, 1u);
  ASSERT_EQ((*spool)->pending().size(), 3u);
  EXPECT_EQ((*spool)->pending().front().site(), 4u);
}

// The uplink counts what it has sent from the front of the spool, so an
// acknowledgement only ever takes a prefix; what is acknowledged further
// back goes when it reaches the front.
TEST(Spool, AcknowledgementsTakeThePrefixOnly) {
  testing::ScratchDir dir;
  Result<std::unique_ptr<Spool>> spool = Spool::Open(dir.path());
  ASSERT_TRUE(spool.ok()) << spool.error().message;
  auto a = Samples({0, 4, 0});  // site 0 #1, site 4 #1, site 0 #2
  ASSERT_TRUE((*spool)->Add(&a).ok());
  Result<size_t> dropped = (*spool)->Acknowledge(Acked(0, 2));
  ASSERT_TRUE(dropped.ok());
  EXPECT_EQ(*dropped, 1u);
  ASSERT_EQ((*spool)->pending().size(), 2u);
  dropped = (*spool)->Acknowledge(Acked(4, 1));
  ASSERT_TRUE(dropped.ok());
  EXPECT_EQ(*dropped, 2u);
  EXPECT_TRUE((*spool)->pending().empty());
}

// Only a server holding another device's samples can say it holds more
// than this node made.
TEST(Spool, AServerHoldingSamplesThisNodeNeverMadeIsFoundOut) {
  testing::ScratchDir dir;
  Result<std::unique_ptr<Spool>> spool = Spool::Open(dir.path());
  ASSERT_TRUE(spool.ok()) << spool.error().message;
  auto a = Samples({4, 4, 4});
  ASSERT_TRUE((*spool)->Add(&a).ok());
  EXPECT_TRUE((*spool)->CheckHeld(Acked(4, 3)).ok());
  EXPECT_TRUE((*spool)->CheckHeld(Acked(0, 0)).ok());
  const Status beyond = (*spool)->CheckHeld(Acked(4, 4));
  ASSERT_FALSE(beyond.ok());
  EXPECT_NE(beyond.error().message.find("this node made only 3"), std::string::npos)
      << beyond.error().message;
  EXPECT_FALSE((*spool)->CheckHeld(Acked(0, 1)).ok());
  EXPECT_EQ((*spool)->pending().size(), 3u);
}

// After a power cut the spool can lack a tail the server stored: its
// numbers are taken, so what the node has not sent yet is numbered after
// them, and stays so when the node starts again.
TEST(Spool, AServerHoldingMoreThanThisNodeMadeGetsTheNextNumbersTaken) {
  testing::ScratchDir dir;
  {
    Result<std::unique_ptr<Spool>> spool = Spool::Open(dir.path());
    ASSERT_TRUE(spool.ok()) << spool.error().message;
    auto a = Samples({4, 4, 4, 0});
    ASSERT_TRUE((*spool)->Add(&a).ok());
    Result<std::string> nothing = (*spool)->Rebase(Acked(4, 3));
    ASSERT_TRUE(nothing.ok());
    EXPECT_TRUE(nothing->empty());
    Result<std::string> said = (*spool)->Rebase(Acked(4, 10));
    ASSERT_TRUE(said.ok()) << said.error().message;
    EXPECT_NE(said->find("holds up to 10, this node made 3, 3 unsent samples"), std::string::npos)
        << *said;
    std::vector<uint64_t> seq;
    for (const auto& s : (*spool)->pending()) seq.push_back(s.site() == 4 ? s.sequence() : 0);
    EXPECT_EQ(seq, (std::vector<uint64_t>{11, 12, 13, 0}));
  }
  Result<std::unique_ptr<Spool>> again = Spool::Open(dir.path());
  ASSERT_TRUE(again.ok()) << again.error().message;
  ASSERT_EQ((*again)->pending().size(), 4u);
  auto b = Samples({4});
  ASSERT_TRUE((*again)->Add(&b).ok());
  EXPECT_EQ(b[0].sequence(), 14u);
  uint64_t site4 = 0;
  for (const auto& s : (*again)->pending()) site4 += s.site() == 4;
  EXPECT_EQ(site4, 4u);  // 11-13 and 14, not the old 1-3 as well
}

TEST(Spool, SurvivesARestartWithTheSameRunAndSequence) {
  testing::ScratchDir dir;
  uint64_t run = 0;
  {
    Result<std::unique_ptr<Spool>> spool = Spool::Open(dir.path());
    ASSERT_TRUE(spool.ok());
    run = (*spool)->run_id();
    auto a = Samples({1, 1, 1});
    ASSERT_TRUE((*spool)->Add(&a).ok());
    ASSERT_TRUE((*spool)->Acknowledge(Acked(1, 2)).ok());
    ASSERT_TRUE((*spool)->SaveState().ok());
  }  // the node stops (or crashes) here
  Result<std::unique_ptr<Spool>> again = Spool::Open(dir.path());
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ((*again)->run_id(), run);
  ASSERT_EQ((*again)->pending().size(), 1u);
  EXPECT_EQ((*again)->pending().front().sequence(), 3u);
  auto b = Samples({1});
  ASSERT_TRUE((*again)->Add(&b).ok());
  EXPECT_EQ(b[0].sequence(), 4u);
}

TEST(Spool, UnreadableStateNamesTheLine) {
  testing::ScratchDir dir;
  ASSERT_TRUE(WriteFileAtomically(dir.path() / "state", "run 5\nnext x y\n").ok());
  Result<std::unique_ptr<Spool>> spool = Spool::Open(dir.path());
  ASSERT_FALSE(spool.ok());
  EXPECT_NE(spool.error().message.find("state:2"), std::string::npos) << spool.error().message;
}

TEST(Spool, AHelloDeclaresTheSitesStillWaitingInTheSpool) {
  std::deque<wire::SensorSample> pending;
  for (wire::SensorSample& s : Samples({4, 11})) pending.push_back(s);
  const SiteMask waist = SiteMask().set(11);
  // Restarted with the chest remote gone, its samples still spooled.
  EXPECT_EQ(HelloSites(waist, pending), SiteMask().set(11).set(4));
  EXPECT_EQ(HelloSites(waist, {}), waist);
  EXPECT_TRUE(HelloSites(SiteMask(), pending).none()) << "the server's default set";
}

}  // namespace
}  // namespace posewatch
