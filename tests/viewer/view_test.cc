#include "viewer/view/replay_control.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <ctime>

#include <gtest/gtest.h>

#include "common/bvh/bvh_reader.h"
#include "tests/support/test_paths.h"
#include "viewer/render/orbit_camera.h"
#include "viewer/view/frame_source.h"
#include "viewer/view/screen_layout.h"

namespace posewatch {
namespace {

TEST(ReplayControl, KeysSeekWithinTheReplayAndKeepTheSpeedInRange) {
  ReplayState s{10, 60, 1, false};
  EXPECT_DOUBLE_EQ(Apply(s, ReplayKey::kBack).time, 5);
  EXPECT_DOUBLE_EQ(
      Apply(Apply(Apply(s, ReplayKey::kBack), ReplayKey::kBack), ReplayKey::kBack).time, 0);
  EXPECT_DOUBLE_EQ(Apply({58, 60, 1, false}, ReplayKey::kForward).time, 60);
  ReplayState fast = s;
  for (int i = 0; i < 10; ++i) fast = Apply(fast, ReplayKey::kFaster);
  EXPECT_DOUBLE_EQ(fast.speed, 16);
  ReplayState slow = s;
  for (int i = 0; i < 10; ++i) slow = Apply(slow, ReplayKey::kSlower);
  EXPECT_DOUBLE_EQ(slow.speed, 1.0 / 16);
  EXPECT_TRUE(Apply(s, ReplayKey::kPause).paused);
}

TEST(ReplayControl, TheEndPausesAndSpaceStartsAgain) {
  ReplayState s{59, 60, 2, false};
  EXPECT_FALSE(Advance(&s, 0.5));
  EXPECT_DOUBLE_EQ(s.time, 59.5);
  EXPECT_TRUE(Advance(&s, 1));
  EXPECT_DOUBLE_EQ(s.time, 60);
  EXPECT_TRUE(s.paused);
  EXPECT_FALSE(Advance(&s, 1));  // paused: stays
  s = Apply(s, ReplayKey::kPause);
  EXPECT_FALSE(s.paused);
  EXPECT_DOUBLE_EQ(s.time, 0);
  EXPECT_EQ(ReplayLine("x.bvh", {65, 3600, 2, true}),
            "replay x.bvh  0:01:05 / 1:00:00  speed 2x  [paused]");
}

TEST(LocalReplaySource, HeadlessItShowsEveryFrameOnceThenEnds) {
  const std::filesystem::path file = testing::MocapDir() / "xia" / "old_13_000.bvh";
  Result<std::unique_ptr<FrameSource>> source =
      LocalReplaySource(file, testing::SkeletonDir(), 1, {.headless = true});
  ASSERT_TRUE(source.ok()) << source.error().message;
  BodyPose body;
  int shown = 0;
  ViewFrame f;
  for (; shown < 100000; ++shown) {
    f = (*source)->Next(0.5, &body);  // wall time does not count headless
    if (f.ended) break;
  }
  Result<Take> take = ReadBvhFile(file);
  ASSERT_TRUE(take.ok());
  EXPECT_NEAR(shown, take->frame_count, 1);
  // The major bones of cmu31's [humanoid] table, and the crown of the head.
  EXPECT_EQ(body.joints.size(), 23u);
  ASSERT_FALSE(f.lines.lines.empty());
  EXPECT_NE(f.lines.lines[0].first.find("old_13_000.bvh"), std::string::npos);
  EXPECT_NE(f.lines.lines[0].first.find("[paused]"), std::string::npos);
  // Space at the end starts it again.
  (*source)->OnReplayKey(ReplayKey::kPause);
  EXPECT_FALSE((*source)->Next(0, &body).ended);

  Result<std::unique_ptr<FrameSource>> missing =
      LocalReplaySource("nothere.bvh", testing::SkeletonDir(), 1, {});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("nothere.bvh"), std::string::npos);
}

// A person, not a rig: the trunk, head and limbs, thick where a body is,
// with no finger or twist bone; a rig without humanoid names shows whole.
TEST(BodyShape, MajorBonesOnlyWithAPersonsThickness) {
  Result<Take> take = ReadBvhFile(testing::MocapDir() / "xia" / "old_13_000.bvh");
  ASSERT_TRUE(take.ok());
  const Skeleton& sk = take->skeleton;
  std::vector<std::string> humanoid(sk.joints.size());
  const auto name = [&](const char* joint, const char* bone) { humanoid[sk.Find(joint)] = bone; };
  name("Hips", "Hips");
  name("Spine1", "Chest");
  name("Neck", "Neck");
  name("Head", "Head");
  name("LeftUpLeg", "LeftUpperLeg");
  name("LeftLeg", "LeftLowerLeg");
  name("LeftHandIndex1", "LeftIndexProximal");  // a finger: not drawn
  std::vector<glm::dquat> rest(sk.joints.size(), glm::dquat(1, 0, 0, 0));
  BodyShape shape(sk, 0.056444444, humanoid);
  BodyPose body;
  shape.Pose({0, 1, 0}, rest, &body);
  // In the rig's joint order: hips, thigh, shin, chest, neck, head, crown.
  ASSERT_EQ(body.joints.size(), 7u);
  EXPECT_EQ(body.parents[0], -1);
  for (size_t i = 1; i < body.parents.size(); ++i) EXPECT_GE(body.parents[i], 0);
  EXPECT_GT(body.radii[3], 0.1f);  // the chest
  EXPECT_LT(body.radii[2], 0.1f);  // the thigh (ending at the knee), thinner
  EXPECT_EQ(body.parents[3], 0);   // the chest hangs from the hips, LowerBack and Spine folded
  EXPECT_GT(body.joints[6].y, body.joints[5].y + 0.1f);  // the crown, above the head

  BodyShape whole(sk, 0.056444444, {});
  whole.Pose({0, 1, 0}, rest, &body);
  EXPECT_EQ(body.joints.size(), sk.joints.size());
}

wire::Alert MakeAlert(uint64_t id, const char* kind, wire::Severity severity,
                      wire::AlertState state, int64_t raised_us) {
  wire::Alert a;
  a.set_id(id);
  a.set_kind(kind);
  a.set_severity(severity);
  a.set_state(state);
  a.set_message(std::string("message of ") + kind);
  a.set_raised_time_us(raised_us);
  return a;
}

// Local time in these tests is UTC; the process's own zone comes back after.
class ViewWords : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const char* tz = std::getenv("TZ")) saved_ = tz;
    setenv("TZ", "UTC", 1);
    tzset();
  }
  void TearDown() override {
    if (saved_) {
      setenv("TZ", saved_->c_str(), 1);
    } else {
      unsetenv("TZ");
    }
    tzset();
  }
  std::optional<std::string> saved_;
};

constexpr int64_t k1402 = (14 * 3600 + 2 * 60 + 30) * 1000000LL;  // 14:02:30 on 1 January 1970
constexpr int64_t kSameDay = k1402 + 3600 * 1000000LL, kNextDay = k1402 + 86400 * 1000000LL;

TEST_F(ViewWords, TheBannerShowsTheNewestOpenCriticalAlertInWords) {
  std::deque<wire::Alert> alerts;
  EXPECT_FALSE(AlertBanner(alerts, true, kSameDay));
  alerts.push_back(MakeAlert(1, "fall", wire::SEVERITY_CRITICAL, wire::ALERT_OPEN, k1402));
  alerts.push_back(MakeAlert(2, "remote_lost", wire::SEVERITY_WARNING, wire::ALERT_OPEN, k1402));
  alerts.push_back(
      MakeAlert(3, "long_lying", wire::SEVERITY_CRITICAL, wire::ALERT_ACKNOWLEDGED, k1402));
  std::optional<Banner> b = AlertBanner(alerts, true, kSameDay);
  ASSERT_TRUE(b);
  EXPECT_TRUE(b->critical);  // the fall, though the lost remote came later
  EXPECT_EQ(b->headline, "A fall at 14:02");
  EXPECT_EQ(b->detail, "message of fall");
  EXPECT_EQ(b->action, "Press A to acknowledge (C closes it)");
  // A and C act on the alert the banner shows, not on the newest one.
  EXPECT_EQ(AlertKeyTarget(alerts, false), 1u);
  EXPECT_EQ(AlertKeyTarget(alerts, true), 1u);
  // A family viewer is not told to press what the server refuses it.
  EXPECT_EQ(AlertBanner(alerts, false, kSameDay)->action,
            "The clinic has been alerted; its staff acknowledge it");
  EXPECT_EQ(AlertBanner(alerts, true, kNextDay)->headline, "A fall at 01 Jan 14:02");
  alerts[0].set_state(wire::ALERT_ACKNOWLEDGED);
  b = AlertBanner(alerts, true, kSameDay);
  ASSERT_TRUE(b);
  EXPECT_FALSE(b->critical);
  EXPECT_EQ(b->headline, "A remote stopped sending at 14:02");
  alerts[1].set_state(wire::ALERT_CLOSED);
  EXPECT_FALSE(AlertBanner(alerts, true, kSameDay));  // acknowledged: in the lines only
  EXPECT_EQ(AlertKeyTarget(alerts, false), std::nullopt);
  EXPECT_EQ(AlertKeyTarget(alerts, true), 3u);  // C closes the newest acknowledged one
  EXPECT_EQ(AlertInWords("new_kind_of_alert"), "new kind of alert");
}

// A viewer keeps 20 alerts: the one that goes to make room is never an open fall.
TEST(ViewerLink, AFlappingRemoteCannotPushAnOpenFallOut) {
  std::deque<wire::Alert> alerts;
  alerts.push_back(MakeAlert(1, "fall", wire::SEVERITY_CRITICAL, wire::ALERT_OPEN, k1402));
  for (uint64_t id = 2; id <= 40; ++id) {
    alerts.push_back(MakeAlert(id, id % 2 ? "remote_back" : "remote_lost", wire::SEVERITY_WARNING,
                               wire::ALERT_OPEN, k1402));
    alerts.back().set_state(wire::ALERT_CLOSED);
    if (alerts.size() > kKeptAlerts) DropOneAlert(&alerts);
  }
  ASSERT_EQ(alerts.size(), kKeptAlerts);
  EXPECT_EQ(alerts.front().id(), 1u);
  // With nothing closed or acknowledged, the oldest goes.
  for (wire::Alert& a : alerts) a.set_state(wire::ALERT_OPEN);
  DropOneAlert(&alerts);
  EXPECT_NE(alerts.front().id(), 1u);
}

TEST_F(ViewWords, ConnectionTroubleIsSaidInWordsWithItsTime) {
  LinkSnapshot snap;
  snap.connected = false;
  snap.down_since_us = k1402;
  EXPECT_EQ(LinkTrouble(snap, kSameDay), "connecting to the clinic server");  // no try failed yet
  snap.problem = "connect: Connection refused";
  EXPECT_EQ(LinkTrouble(snap, kSameDay),
            "the clinic server is not answering since 14:02; trying again");
  snap.problem = "handshake: certificate verify failed";
  EXPECT_EQ(LinkTrouble(snap, kSameDay),
            "the clinic server's identity cannot be checked since 14:02; trying again");
  snap.problem = "read: stream truncated (SSL routines)";  // a server restart, not a certificate
  EXPECT_EQ(LinkTrouble(snap, kSameDay),
            "the clinic server is not answering since 14:02; trying again");
  Lines lines;
  LiveOverlay(snap, "ward-3", kSameDay, &lines);
  ASSERT_GE(lines.lines.size(), 2u);
  EXPECT_EQ(lines.lines[1].first, LinkTrouble(snap, kSameDay));  // not the raw error
  snap.connected = true;
  EXPECT_EQ(LinkTrouble(snap, kSameDay), "");
  // A request refused while the link stays up is shown.
  snap.problem = "server: only clinic staff acknowledge or close alerts";
  lines = {};
  LiveOverlay(snap, "ward-3", kSameDay, &lines);
  EXPECT_TRUE(std::any_of(lines.lines.begin(), lines.lines.end(),
                          [&](const auto& l) { return l.first == snap.problem; }));
}

wire::SessionStatus DayOfActivities() {
  wire::SessionStatus st;
  const auto segment = [](wire::ActivitySegment* s, const char* label, double a, double b) {
    s->set_label(label);
    s->set_start(a);
    s->set_end(b);
  };
  segment(st.add_recent_activities(), "walk", 0, 60);
  segment(st.add_recent_activities(), "sit", 60, 360);
  segment(st.mutable_current_activity(), "walk", 360, 400);
  (*st.mutable_posture_seconds())["upright"] = 100;
  (*st.mutable_posture_seconds())["sitting"] = 300;
  return st;
}

TEST(ActivityStrip, SpansTheTakesActivitiesWithTheirTotals) {
  EXPECT_TRUE(MakeActivityStrip(wire::SessionStatus()).spans.empty());
  // Times from the network that are no times are left out, and not printed.
  wire::SessionStatus bad;
  bad.add_recent_activities()->set_label("walk");
  bad.mutable_recent_activities(0)->set_end(INFINITY);
  EXPECT_TRUE(MakeActivityStrip(bad).spans.empty());
  EXPECT_EQ(Clock(NAN), "?:??:??");
  EXPECT_EQ(Clock(1e300), "?:??:??");
  EXPECT_EQ(Clock(-1), "?:??:??");
  EXPECT_EQ(Clock(3725), "1:02:05");
  const ActivityStrip strip = MakeActivityStrip(DayOfActivities());
  ASSERT_EQ(strip.spans.size(), 3u);
  EXPECT_EQ(strip.begin, 0);
  EXPECT_EQ(strip.end, 400);  // the activity in progress included
  EXPECT_EQ(strip.spans[1].label, "sit");
  EXPECT_EQ(strip.spans[0].colour, strip.spans[2].colour);  // one colour per activity
  EXPECT_NE(strip.spans[0].colour, strip.spans[1].colour);
  EXPECT_EQ(strip.legend,
            "recent:  sit 0:05:00  walk 0:01:40; take: upright 0:01:40, sitting 0:05:00");
}

TEST(ActivityStrip, TheLegendGivesTodaysTotalsWhenTheServerSendsThem) {
  wire::SessionStatus st = DayOfActivities();
  (*st.mutable_today_activity_seconds())["walk"] = 3725;
  (*st.mutable_today_activity_seconds())["sit"] = 7200;
  (*st.mutable_today_activity_seconds())["lie"] = NAN;  // from the network: left out
  (*st.mutable_today_posture_seconds())["lying"] = 600;
  (*st.mutable_today_posture_seconds())["upright"] = -5;
  const ActivityStrip strip = MakeActivityStrip(st);
  ASSERT_EQ(strip.spans.size(), 3u);  // the spans are still the recent ones
  EXPECT_EQ(strip.legend, "today:  sit 2:00:00  walk 1:02:05; lying 0:10:00");
  // Nothing but values that are no times: nothing to say.
  wire::SessionStatus junk;
  (*junk.mutable_today_activity_seconds())["walk"] = NAN;
  EXPECT_TRUE(MakeActivityStrip(junk).legend.empty());
  // Between takes: no spans, and the day's totals still shown.
  wire::SessionStatus between;
  (*between.mutable_today_posture_seconds())["sitting"] = 60;
  const ActivityStrip idle = MakeActivityStrip(between);
  EXPECT_TRUE(idle.spans.empty());
  EXPECT_EQ(idle.legend, "today:  sitting 0:01:00");
  ViewFrame frame;
  frame.strip = idle;
  ScreenLayout layout;
  LayOutScreen(frame, 640, 480, false, &layout);
  bool shown = false;
  for (const auto& t : layout.texts) shown |= t.text == idle.legend;
  EXPECT_TRUE(shown);
}

TEST(ScreenLayout, BannerOnTopStripAtTheBottomHelpOnAsk) {
  ViewFrame frame;
  frame.lines.Add("posewatch  session ward-3", kWhite);
  ScreenLayout layout;
  LayOutScreen(frame, 640, 480, false, &layout);
  EXPECT_TRUE(layout.boxes.empty());
  ASSERT_EQ(layout.texts.size(), 2u);  // the line and the "? keys" hint
  EXPECT_EQ(layout.texts[0].y, 12);
  EXPECT_EQ(layout.texts[1].text, "? keys");

  frame.banner = Banner{"A fall at 14:02", "a fall", "Press A", true};
  frame.strip = MakeActivityStrip(DayOfActivities());
  LayOutScreen(frame, 640, 480, false, &layout);
  ASSERT_GE(layout.boxes.size(), 5u);  // banner, strip background, three spans
  const ScreenBox& banner = layout.boxes[0];
  EXPECT_EQ(banner.y, 0);
  EXPECT_EQ(banner.width, 640);
  EXPECT_EQ(banner.colour, kBannerRed);
  const auto line = std::find_if(layout.texts.begin(), layout.texts.end(), [](const ScreenText& t) {
    return t.text.starts_with("posewatch");
  });
  ASSERT_NE(line, layout.texts.end());
  EXPECT_GT(line->y, banner.height);  // the lines move down below the banner
  const ScreenBox& bar = layout.boxes[1];
  EXPECT_GT(bar.y, 400);
  EXPECT_LT(bar.y + bar.height, 480);
  const ScreenBox& sit = layout.boxes[3];
  EXPECT_NEAR(sit.x, bar.x + bar.width * 60 / 400, 1e-3);
  EXPECT_NEAR(sit.width, bar.width * 300 / 400, 1e-3);

  // Nothing runs out of the window: a long message is cut with "...".
  frame.banner->detail = std::string(500, 'x');
  LayOutScreen(frame, 640, 480, false, &layout);
  for (const ScreenText& t : layout.texts) {
    EXPECT_LE(t.x + t.text.size() * 6 * t.scale, 640 - 12) << t.text;
  }
  EXPECT_TRUE(layout.texts[1].text.ends_with("...")) << layout.texts[1].text;

  // The help covers the middle, and the lines are not drawn through it.
  LayOutScreen(frame, 640, 480, true, &layout);
  EXPECT_NE(std::find_if(layout.texts.begin(), layout.texts.end(),
                         [](const ScreenText& t) { return t.text == kKeyHelp[0]; }),
            layout.texts.end());
  EXPECT_EQ(std::find_if(layout.texts.begin(), layout.texts.end(),
                         [](const ScreenText& t) { return t.text.starts_with("posewatch"); }),
            layout.texts.end());
}

TEST(OrbitCamera, TheBodyNeverRunsOutOfFrame) {
  OrbitCamera camera;
  camera.Follow({0, 1, 0}, 1);
  EXPECT_EQ(camera.target, glm::vec3(0, 1, 0));
  // 2 m per frame (a replay at 16x): the smoothing alone would fall behind.
  for (int f = 1; f <= 10; ++f) {
    const glm::vec3 body(2.0f * f, 1, 0);
    camera.Follow(body, 0.05f);
    EXPECT_LE(glm::length(glm::vec2(body.x - camera.target.x, body.z - camera.target.z)),
              OrbitCamera::kMaxLag + 1e-5f);
  }
  camera.Follow({20.1f, 1, 0}, 0.05f);  // a small step is smoothed, not snapped
  EXPECT_LT(camera.target.x, 20.1f - 0.01f);
}

}  // namespace
}  // namespace posewatch
