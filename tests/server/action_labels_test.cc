#include "server/database/action_labels.h"

#include <fstream>

#include <gtest/gtest.h>

#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

TEST(ActionLabels, EarliestKeywordWins) {
  EXPECT_EQ(LabelFromDescription("walk"), "walk");
  EXPECT_EQ(LabelFromDescription("run/jog"), "run");
  EXPECT_EQ(LabelFromDescription("playground - climb, jump down, dangle"), "climb");
  EXPECT_EQ(LabelFromDescription("playground - forward jumps, turn around"), "jump");
  EXPECT_EQ(LabelFromDescription("bend over, scoop up, rise, lift arm"), "lift");
  EXPECT_EQ(LabelFromDescription("punch/strike"), "box");
  EXPECT_EQ(LabelFromDescription("dance - sideways steps, pirouette"), "dance");
  EXPECT_EQ(LabelFromDescription("Sit down on a chair"), "sit");
  EXPECT_EQ(LabelFromDescription("wave-both-hands"), "wave");
  EXPECT_EQ(LabelFromDescription("walk-turn-left"), "walk");
  EXPECT_EQ(LabelFromDescription("wash self"), "other");
}

TEST(ActionLabels, KeywordsMatchWholeWordStarts) {
  EXPECT_EQ(LabelFromDescription("playground"), "other");     // not "lay"
  EXPECT_EQ(LabelFromDescription("elbow circles"), "other");  // not "bow"
  EXPECT_EQ(LabelFromDescription("turn around"), "other");    // not "run"
}

TEST(ActionLabels, EveryLabelIsListed) {
  const std::vector<std::string>& labels = ActionLabels();
  EXPECT_EQ(labels.back(), "other");
  for (const char* l :
       {"walk", "run", "sit", "lie", "lift", "box", "jump", "climb", "dance", "wave"}) {
    EXPECT_NE(std::find(labels.begin(), labels.end(), l), labels.end()) << l;
  }
}

TEST(TakeDescriptions, ComeFromEachCollectionsConvention) {
  Result<TakeDescriptions> d = TakeDescriptions::Load({testing::MocapDir() / "cmu-cc"});
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->Describe("cmu-cc/002_03.bvh"), "run/jog");
  EXPECT_EQ(d->Describe("cmu-cc/006_10.bvh"), "basketball - forward dribble, 90-degree left turns");
  EXPECT_EQ(d->Describe("x/dataset-2_wave-left-hand_elderly_012.bvh"), "wave-left-hand");
  EXPECT_EQ(d->Describe("x/old_13_000.bvh"), "old_13_000");
}

TEST(TakeDescriptions, MalformedCsvNamesFileAndLine) {
  testing::ScratchDir dir;
  {
    std::ofstream out(dir.path() / "my_descriptions.csv");
    out << "\"Subject\",\"Trial #\",\"Motion Description\"\n1,1,\"walk\"\nten,2,\"run\"\n";
  }
  Result<TakeDescriptions> d = TakeDescriptions::Load({dir.path()});
  ASSERT_FALSE(d);
  EXPECT_NE(d.error().message.find("my_descriptions.csv:3: Subject and Trial # must be numbers"),
            std::string::npos)
      << d.error().message;
}

}  // namespace
}  // namespace posewatch
