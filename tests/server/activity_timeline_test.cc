#include "server/surveillance/activity_timeline.h"

#include <cmath>

#include <gtest/gtest.h>

namespace posewatch {
namespace {

// Labels at 30 Hz from a list of (label, seconds).
void Feed(ActivityTimeline* t, std::vector<std::pair<std::string, double>> parts, double* time) {
  for (const auto& [label, seconds] : parts) {
    for (int f = 0; f < std::max(1, static_cast<int>(std::lround(seconds * 30))); ++f) {
      t->Push(*time, label, 0.8);
      *time += 1.0 / 30;
    }
  }
}

TEST(ActivityTimeline, OneMislabelledFrameDoesNotSplitASegment) {
  ActivityTimeline t(2.0);
  double time = 0;
  Feed(&t, {{"walk", 5}, {"sit", 1.0 / 30}, {"walk", 5}}, &time);
  EXPECT_TRUE(t.segments().empty());
  ASSERT_TRUE(t.current());
  EXPECT_EQ(t.current()->label, "walk");
  t.Finish();
  ASSERT_EQ(t.segments().size(), 1u);
  EXPECT_NEAR(t.segments()[0].end, 10, 0.05);
}

TEST(ActivityTimeline, ASegmentStartsWhenItsLabelFirstAppeared) {
  ActivityTimeline t(2.0);
  double time = 0;
  Feed(&t, {{"walk", 4}, {"sit", 1.5}, {"walk", 0.1}, {"sit", 6}}, &time);
  ASSERT_EQ(t.segments().size(), 1u);
  EXPECT_EQ(t.segments()[0].label, "walk");
  // The brief walk at 5.5 s interrupted the sitting before it had lasted, so
  // sitting counts from 5.6 s, and the walk segment runs until then.
  ASSERT_TRUE(t.current());
  EXPECT_EQ(t.current()->label, "sit");
  EXPECT_NEAR(t.current()->start, 5.6, 0.05);
  EXPECT_NEAR(t.segments()[0].end, 5.6, 0.05);
  EXPECT_NEAR(t.segments()[0].confidence, 0.8, 1e-9);
}

TEST(ActivityTimeline, SummaryCountsTimeTransitionsAndSteps) {
  ActivityTimeline t(1.0);
  double time = 0;
  // Heel strikes every 0.5 s per foot while walking (10-16 s, 21-25 s).
  for (int i = 0; i < 2500; ++i) {
    const double s = i * 0.01;
    const bool walking = (s > 10.1 && s < 15.9) || (s > 21.1 && s < 24.9);
    for (int ankle : {0, 1}) {
      const int phase = (i + 25 * ankle) % 50;
      t.PushStep(static_cast<ActivityTimeline::StepSensor>(ankle), s,
                 walking && phase < 3 ? 15.0 : 9.8);
    }
  }
  // (The steps arrive first here; live they are interleaved with the labels.)
  Feed(&t, {{"sit", 10}, {"walk", 6}, {"sit", 5}, {"walk", 4}}, &time);
  t.Finish();
  const ActivitySummary s = t.Summarize();
  EXPECT_NEAR(s.seconds.at("sit"), 15, 0.1);
  EXPECT_NEAR(s.walking_seconds, 10, 0.1);
  EXPECT_EQ(s.sit_to_stand, 2);
  EXPECT_NEAR(s.steps, 40, 3);  // 2 feet x 2 per second x about 10 s
  ASSERT_EQ(t.segments().size(), 4u);
  EXPECT_NEAR(t.segments()[1].steps, 24, 2);
}

}  // namespace
}  // namespace posewatch
