#include "server/session/take_pipeline.h"

#include <gtest/gtest.h>

#include "common/bvh/bvh_reader.h"
#include "common/motion/prepared_take.h"
#include "common/sensors/virtual_sensors.h"
#include "server/database/database_cache.h"
#include "server/eval/fall_simulation.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

// Everything a pipeline reports, as it reports it.
struct RecordedOutput : TakeOutput {
  struct Pose {
    uint64_t sequence;
    bool trunk_only;
    int64_t received_us;
  };
  struct Ended {
    int64_t recording_id;
    bool written;
    int64_t samples, poses;
  };
  std::vector<Pose> poses;
  std::vector<AlertEvent> alerts;
  std::vector<std::pair<ActivitySegment, int64_t>> segments;  // with start_us
  std::vector<PostureSegment> postures;
  std::vector<int64_t> recording_ids;  // of every segment and posture
  int progress = 0;
  double last_progress_time = -1;
  std::vector<Ended> ended;

  void OnPose(std::shared_ptr<wire::Envelope> pose, int64_t received_us) override {
    poses.push_back({pose->pose().sequence(), pose->pose().trunk_only(), received_us});
  }
  void OnAlert(const AlertEvent& event) override { alerts.push_back(event); }
  void OnSegment(int64_t recording_id, const ActivitySegment& s, int64_t start_us) override {
    segments.emplace_back(s, start_us);
    recording_ids.push_back(recording_id);
  }
  void OnPosture(int64_t recording_id, const PostureSegment& p, int64_t) override {
    postures.push_back(p);
    recording_ids.push_back(recording_id);
  }
  void OnProgress(const TakeProgress& p) override {
    EXPECT_GT(p.time, last_progress_time);
    last_progress_time = p.time;
    ++progress;
  }
  void OnTakeEnded(int64_t recording_id, bool written, int64_t samples, int64_t poses) override {
    ended.push_back({recording_id, written, samples, poses});
  }
  bool Alerted(const std::string& kind) const {
    for (const AlertEvent& a : alerts) {
      if (a.kind == kind) return true;
    }
    return false;
  }
};

constexpr double kRate = 100;
constexpr int64_t kTakeStartUs = 1'700'000'000'000'000;  // the capture node's clock

class TakePipelineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    DatabaseParams params;
    params.features = FeatureSet::kAccOri;
    Result<OpenedDatabase> db =
        OpenDatabase({testing::MocapDir() / "xia"}, params, testing::SkeletonDir(), "-");
    ASSERT_TRUE(db) << db.error().message;
    db_ = new OpenedDatabase(std::move(*db));
    Result<std::vector<SkeletonMapping>> m = LoadMappings(testing::SkeletonDir());
    ASSERT_TRUE(m) << m.error().message;
    mappings_ = new std::vector<SkeletonMapping>(std::move(*m));
    Result<std::unique_ptr<Reconstructor>> probe =
        Reconstructor::Create(db_->db, TakePipelineOptions().reconstructor);
    ASSERT_TRUE(probe) << probe.error().message;
    labels_ = new std::vector<std::string>((*probe)->labels());
  }
  static void TearDownTestSuite() {
    delete db_;
    delete mappings_;
    delete labels_;
  }
  void SetUp() override {
    ASSERT_TRUE(db_ && mappings_ && labels_) << "no database";
    sets_ = std::make_unique<DatabaseSets>(db_->db);
  }

  TakePipeline MakePipeline() {
    TakePipelineOptions o;
    o.labels = *labels_;
    return TakePipeline(*sets_, std::move(o), out_,
                        [this](const std::string& line) { log_.push_back(line); });
  }
  // The whole take FILE through a pipeline, live, as WORN; returns its frames.
  size_t RunTake(const std::string& file, const SensorSet& worn, int64_t samples) {
    const std::vector<MergedFrame> frames = Frames(file, worn);
    TakePipeline pipeline = MakePipeline();
    pipeline.Start(Start(worn));
    for (const MergedFrame& f : frames) pipeline.Push(f, true);
    pipeline.End(samples);
    EXPECT_FALSE(pipeline.in_take());
    return frames.size();
  }
  TakeStart Start(SensorSet worn) const {
    return {scratch_.path() / "poses.bvh", std::move(worn), /*recording_id=*/7};
  }

  // The simulated remotes of the xia take FILE (a fall appended when FALL is
  // given), as the merger hands them on: the worn set's sites present.
  std::vector<MergedFrame> Frames(const std::string& file, const SensorSet& worn,
                                  const FallSpec* fall = nullptr) const {
    Result<PreparedTake> take = PrepareTake(testing::MocapDir() / "xia" / file, *mappings_, kRate);
    EXPECT_TRUE(take) << take.error().message;
    if (!take) return {};
    GlobalTrack global = take->global;
    if (fall) {
      const glm::dvec3 up = take->mapping->up;
      double ground = 1e300;
      for (int j = 0; j < global.joint_count; ++j) {
        ground = std::min(ground, glm::dot(global.Position(0, j), up));
      }
      global =
          ComputeGlobalTrack(take->take.skeleton, SimulateFall(take->track, *fall, up, ground));
    }
    const SensorTrack sensors = ComputeVirtualSensors(global, kRate, take->joints, *take->mapping);
    std::vector<MergedFrame> frames(sensors.frame_count);
    for (int f = 0; f < sensors.frame_count; ++f) {
      MergedFrame& m = frames[f];
      m.input.time = f / kRate;
      m.input.readings = sensors.frames[f];
      for (SensorSite s : worn.sites) m.input.present.set(static_cast<int>(s));
      m.host_time_us = kTakeStartUs + static_cast<int64_t>(f * 1e6 / kRate);
      m.sent_time_us = WallClockMicros();
      m.received_us = f + 1;
    }
    return frames;
  }

  static OpenedDatabase* db_;
  static std::vector<SkeletonMapping>* mappings_;
  static std::vector<std::string>* labels_;
  std::unique_ptr<DatabaseSets> sets_;
  RecordedOutput out_;
  std::vector<std::string> log_;
  testing::ScratchDir scratch_;
};
OpenedDatabase* TakePipelineTest::db_ = nullptr;
std::vector<SkeletonMapping>* TakePipelineTest::mappings_ = nullptr;
std::vector<std::string>* TakePipelineTest::labels_ = nullptr;

TEST_F(TakePipelineTest, FramesBecomePosesInOrderAndTheTakeABvh) {
  const size_t frames = RunTake("neutral_01_000.bvh", db_->db.layout.sensors, 1234);
  ASSERT_FALSE(out_.poses.empty());
  // One pose per database frame, late by the temporal filter, all flushed at the end.
  const double expected = frames * db_->db.params.rate / kRate;
  EXPECT_NEAR(out_.poses.size(), expected, 2);
  for (size_t i = 0; i < out_.poses.size(); ++i) {
    EXPECT_EQ(out_.poses[i].sequence, i + 1);
    EXPECT_FALSE(out_.poses[i].trunk_only);
  }
  EXPECT_GT(out_.poses.front().received_us, 0);
  EXPECT_EQ(out_.poses.back().received_us, 0);  // flushed: completes no received frame
  EXPECT_EQ(out_.progress, static_cast<int>(frames));
  ASSERT_EQ(out_.ended.size(), 1u);
  EXPECT_EQ(out_.ended[0].recording_id, 7);
  EXPECT_TRUE(out_.ended[0].written);
  EXPECT_EQ(out_.ended[0].samples, 1234);
  EXPECT_EQ(out_.ended[0].poses, static_cast<int64_t>(out_.poses.size()));
  Result<Take> bvh = ReadBvhFile(scratch_.path() / "poses.bvh");
  ASSERT_TRUE(bvh) << bvh.error().message;
  EXPECT_EQ(bvh->frame_count, static_cast<int>(out_.poses.size()));
  // Every segment closed, on the capture node's clock, of the take's recording.
  ASSERT_FALSE(out_.segments.empty());
  for (const auto& [segment, start_us] : out_.segments) {
    EXPECT_EQ(start_us, kTakeStartUs + static_cast<int64_t>(segment.start * 1e6));
  }
  for (int64_t id : out_.recording_ids) EXPECT_EQ(id, 7);
  EXPECT_FALSE(out_.Alerted("fall"));  // a walk
}

TEST_F(TakePipelineTest, RebuiltFramesGoIntoTheBvhButReportNothing) {
  const SensorSet& worn = db_->db.layout.sensors;
  const std::vector<MergedFrame> frames = Frames("neutral_01_000.bvh", worn);
  TakePipeline pipeline = MakePipeline();
  pipeline.Start(Start(worn));
  const size_t half = frames.size() / 2;
  for (size_t f = 0; f < half; ++f) pipeline.Push(frames[f], false);
  EXPECT_TRUE(out_.poses.empty());
  EXPECT_TRUE(out_.segments.empty());
  EXPECT_TRUE(out_.alerts.empty());
  for (size_t f = half; f < frames.size(); ++f) pipeline.Push(frames[f], true);
  pipeline.End(0);
  ASSERT_FALSE(out_.poses.empty());
  // The live poses carry on the rebuilt ones' numbers: the BVH holds both.
  EXPECT_GT(out_.poses.front().sequence, 1u);
  ASSERT_EQ(out_.ended.size(), 1u);
  EXPECT_EQ(out_.ended[0].poses, static_cast<int64_t>(out_.poses.back().sequence));
}

TEST_F(TakePipelineTest, AFallIsAlertedFromTheStream) {
  const SensorSet& worn = db_->db.layout.sensors;
  FallSpec fall;
  fall.start = 2.0;
  const std::vector<MergedFrame> frames = Frames("old_13_000.bvh", worn, &fall);
  TakePipeline pipeline = MakePipeline();
  pipeline.Start(Start(worn));
  for (const MergedFrame& f : frames) pipeline.Push(f, true);
  EXPECT_TRUE(out_.Alerted("fall")) << out_.alerts.size() << " alerts";
  for (const AlertEvent& a : out_.alerts) {
    if (a.kind == "fall") {
      EXPECT_GE(a.time, fall.start);
    }
  }
  pipeline.End(0);
}

TEST_F(TakePipelineTest, OneRemoteGivesTheTrunksPostureOnly) {
  RunTake("neutral_01_000.bvh", SensorSetForSites({SensorSite::kWaist}), 0);
  ASSERT_FALSE(out_.poses.empty());
  for (const auto& p : out_.poses) EXPECT_TRUE(p.trunk_only);
  EXPECT_FALSE(out_.postures.empty());  // the take's one posture, closed at its end
}

TEST_F(TakePipelineTest, ABvhThatCannotBeWrittenIsAnAlertAndNotARecording) {
  const SensorSet& worn = db_->db.layout.sensors;
  const std::vector<MergedFrame> frames = Frames("neutral_01_000.bvh", worn);
  TakePipeline pipeline = MakePipeline();
  TakeStart start = Start(worn);
  start.bvh_path = scratch_.path() / "gone" / "poses.bvh";  // no such folder
  pipeline.Start(start);
  ASSERT_GE(frames.size(), 200u);
  for (size_t f = 0; f < 200; ++f) pipeline.Push(frames[f], true);
  pipeline.End(200);
  EXPECT_TRUE(out_.Alerted("recording_failed"));
  ASSERT_EQ(out_.ended.size(), 1u);
  EXPECT_FALSE(out_.ended[0].written);
}

TEST_F(TakePipelineTest, ATakeEndsCleanlyWithNoFrames) {
  TakePipeline pipeline = MakePipeline();
  pipeline.Start(Start(db_->db.layout.sensors));
  pipeline.End(0);
  ASSERT_EQ(out_.ended.size(), 1u);
  EXPECT_TRUE(out_.poses.empty());
}

}  // namespace
}  // namespace posewatch
