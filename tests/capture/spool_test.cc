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

// After a power cut the spool can lack a tail the server stored: on the
// first welcome, what the server holds from the resume point on is taken,
// so what the node made since is numbered after it, and stays so when the
// node starts again. Samples from before the cut stay as they are.
TEST(Spool, ATailLostToAPowerCutGetsItsNumbersTaken) {
  testing::ScratchDir dir;
  {
    Result<std::unique_ptr<Spool>> spool = Spool::Open(dir.path());
    ASSERT_TRUE(spool.ok()) << spool.error().message;
    auto before = Samples({4, 4, 4});  // 1-3, on disk; 4-6 were lost with the cut
    ASSERT_TRUE((*spool)->Add(&before).ok());
  }
  {
    Result<std::unique_ptr<Spool>> spool = Spool::Open(dir.path());
    ASSERT_TRUE(spool.ok()) << spool.error().message;
    auto after = Samples({4, 0, 4});  // made again as 4 and 5
    ASSERT_TRUE((*spool)->Add(&after).ok());
    Result<std::string> said = (*spool)->Rebase(Acked(4, 6));
    ASSERT_TRUE(said.ok()) << said.error().message;
    EXPECT_NE(said->find("holds up to 6, this node had 5 from 4; 2 unsent samples"),
              std::string::npos)
        << *said;
    std::vector<uint64_t> seq;
    for (const auto& s : (*spool)->pending()) seq.push_back(s.site() == 4 ? s.sequence() : 0);
    EXPECT_EQ(seq, (std::vector<uint64_t>{1, 2, 3, 7, 0, 8}));
    // Later welcomes take only numbers this node never made.
    Result<std::string> again = (*spool)->Rebase(Acked(4, 8));
    ASSERT_TRUE(again.ok());
    EXPECT_TRUE(again->empty());
  }
  Result<std::unique_ptr<Spool>> reopened = Spool::Open(dir.path());
  ASSERT_TRUE(reopened.ok()) << reopened.error().message;
  std::vector<uint64_t> seq;
  for (const auto& s : (*reopened)->pending()) seq.push_back(s.site() == 4 ? s.sequence() : 0);
  EXPECT_EQ(seq, (std::vector<uint64_t>{0, 7, 8}));  // 1-6 are the server's
  auto next = Samples({4});
  ASSERT_TRUE((*reopened)->Add(&next).ok());
  EXPECT_EQ(next[0].sequence(), 9u);
  // A position no stream can reach is refused, and changes nothing.
  EXPECT_FALSE((*reopened)->Rebase(Acked(4, ~uint64_t{0})).ok());
  EXPECT_EQ((*reopened)->pending().back().sequence(), 9u);
  // A clean restart: the server holds no more than was made, nothing moves.
  Result<std::string> clean = (*reopened)->Rebase(Acked(4, 8));
  ASSERT_TRUE(clean.ok());
  EXPECT_TRUE(clean->empty());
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
