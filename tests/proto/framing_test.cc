#include "proto/framing.h"

#include <random>

#include <gtest/gtest.h>

namespace posewatch {
namespace {

// One envelope of every message type, each with its fields set.
std::vector<wire::Envelope> EveryMessage() {
  std::vector<wire::Envelope> all;
  wire::Envelope e;
  auto* hello = e.mutable_hello();
  hello->set_protocol_version(kProtocolVersion);
  hello->set_role(wire::ROLE_CAPTURE);
  hello->set_session_id("patient-7");
  hello->set_token("s3cret");
  hello->set_client_name("laptop");
  hello->set_run_id(0x1234567890ull);
  all.push_back(e);
  e.Clear();
  auto* welcome = e.mutable_welcome();
  welcome->set_protocol_version(kProtocolVersion);
  welcome->set_session_id("patient-7");
  auto* pos = welcome->add_received();
  pos->set_site(4);
  pos->set_sequence(99);
  all.push_back(e);
  e.Clear();
  auto* batch = e.mutable_samples();
  for (int i = 0; i < 3; ++i) {
    wire::SensorSample* s = batch->add_samples();
    s->set_site(i);
    s->set_sequence(10 + i);
    s->set_device_time_us(1000 * i);
    s->set_host_time_us(2000 * i);
    s->mutable_accel()->set_y(9.81f);
    s->mutable_gyro()->set_x(0.5f);
    s->mutable_orientation()->set_w(1);
    s->set_buttons(0x0800);
    s->set_flags(wire::SAMPLE_GYRO_VALID);
    s->set_battery(200);
  }
  batch->set_sent_time_us(123456789);
  batch->set_end_of_take(true);
  all.push_back(e);
  e.Clear();
  e.mutable_ack()->add_received()->set_sequence(12);
  all.push_back(e);
  e.Clear();
  auto* sk = e.mutable_skeleton();
  auto* j = sk->add_joints();
  j->set_name("Hips");
  j->set_parent(-1);
  j->set_channels("Xposition Yposition Zposition Zrotation Xrotation Yrotation");
  sk->set_metres_per_unit(0.01);
  sk->set_frame_rate(30);
  sk->add_action_labels("walking");
  all.push_back(e);
  e.Clear();
  auto* pose = e.mutable_pose();
  pose->set_sequence(5);
  pose->set_time(0.25);
  pose->mutable_root_position()->set_y(0.9f);
  for (float v : {1.f, 0.f, 0.f, 0.f}) pose->add_rotations(v);
  pose->set_confidence(0.8f);
  pose->set_source_sent_time_us(42);
  all.push_back(e);
  e.Clear();
  auto* alert = e.mutable_alert();
  alert->set_id(3);
  alert->set_kind("remote_lost");
  alert->set_severity(wire::SEVERITY_WARNING);
  alert->set_message("left ankle remote silent for 1.0 s");
  (*alert->mutable_evidence())["impact_g"] = 3.2;
  alert->set_state(wire::ALERT_ACKNOWLEDGED);
  all.push_back(e);
  e.Clear();
  e.mutable_status()->set_present_sites(0x1F);
  e.mutable_status()->set_pose_rate(30);
  all.push_back(e);
  e.Clear();
  e.mutable_heartbeat()->set_time_us(77);
  all.push_back(e);
  e.Clear();
  e.mutable_error()->set_code(wire::ERROR_BAD_TOKEN);
  e.mutable_error()->set_message("wrong token for session patient-7");
  all.push_back(e);
  e.Clear();
  e.mutable_alert_ack()->set_id(3);
  e.mutable_alert_ack()->set_by("nurse Jo");
  all.push_back(e);
  e.Clear();
  e.mutable_history_request();
  all.push_back(e);
  e.Clear();
  e.mutable_history()->add_recordings()->set_state("complete");
  (*e.mutable_history()->add_days()->mutable_seconds())["walk"] = 120;
  all.push_back(e);
  e.Clear();
  e.mutable_replay_request()->set_recording(4);
  e.mutable_replay_request()->set_speed(2);
  all.push_back(e);
  e.Clear();
  e.mutable_replay_status()->set_duration(61.5);
  all.push_back(e);
  return all;
}

std::string Stream(const std::vector<wire::Envelope>& messages) {
  std::string bytes;
  for (const auto& m : messages) EXPECT_TRUE(AppendFrame(m, &bytes).ok());
  return bytes;
}

TEST(Framing, EveryMessageRoundTrips) {
  const std::vector<wire::Envelope> all = EveryMessage();
  ASSERT_EQ(all.size(), static_cast<size_t>(wire::Envelope::kReplayStatusFieldNumber));
  FrameDecoder decoder;
  decoder.Feed(Stream(all));
  for (const auto& expected : all) {
    wire::Envelope got;
    Result<bool> r = decoder.Next(&got);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_TRUE(*r);
    EXPECT_EQ(got.DebugString(), expected.DebugString());
  }
  wire::Envelope none;
  EXPECT_FALSE(*decoder.Next(&none));
  EXPECT_EQ(decoder.buffered(), 0u);
}

TEST(Framing, ByteByByteFeedingDecodesTheSame) {
  const std::vector<wire::Envelope> all = EveryMessage();
  const std::string bytes = Stream(all);
  FrameDecoder decoder;
  size_t decoded = 0;
  for (char c : bytes) {
    decoder.Feed(std::string_view(&c, 1));
    wire::Envelope got;
    Result<bool> r = decoder.Next(&got);
    ASSERT_TRUE(r.ok()) << r.error().message;
    if (*r) ++decoded;
  }
  EXPECT_EQ(decoded, all.size());
}

// A valid stream cut anywhere: the decoder returns the whole messages before
// the cut, then waits for more; it never errs on a valid prefix, never crashes.
TEST(Framing, EveryTruncationIsAWaitNeverAMessage) {
  const std::vector<wire::Envelope> all = EveryMessage();
  const std::string bytes = Stream(all);
  std::vector<size_t> ends;
  for (size_t at = 0; const auto& m : all)
    ends.push_back(at += kFrameHeaderBytes + m.ByteSizeLong());
  for (size_t cut = 0; cut < bytes.size(); ++cut) {
    FrameDecoder decoder;
    decoder.Feed(std::string_view(bytes).substr(0, cut));
    size_t decoded = 0;
    wire::Envelope got;
    for (;;) {
      Result<bool> r = decoder.Next(&got);
      ASSERT_TRUE(r.ok()) << "cut " << cut << ": " << r.error().message;
      if (!*r) break;
      ++decoded;
    }
    const size_t whole = std::upper_bound(ends.begin(), ends.end(), cut) - ends.begin();
    EXPECT_EQ(decoded, whole) << "cut " << cut;
  }
}

// A frame whose body is cut short but whose length says it is whole: the
// payload no longer parses and is refused.
TEST(Framing, TruncatedPayloadWithMatchingLengthIsRefused) {
  wire::Envelope e = EveryMessage()[2];  // a sample batch
  const std::string payload = e.SerializeAsString();
  int refused = 0;
  for (size_t n = 1; n < payload.size(); ++n) {
    std::string bytes(4, '\0');
    for (int i = 0; i < 4; ++i) bytes[i] = static_cast<char>((n >> (8 * (3 - i))) & 0xFF);
    bytes += payload.substr(0, n);
    FrameDecoder decoder;
    decoder.Feed(bytes);
    wire::Envelope got;
    Result<bool> r = decoder.Next(&got);
    // Some prefixes are themselves valid messages; none may crash or hang.
    if (!r.ok()) ++refused;
  }
  EXPECT_GT(refused, 0);
}

TEST(Framing, OversizedLengthIsRefusedBeforeItArrives) {
  FrameDecoder decoder;
  const char prefix[4] = {0x7F, 0x00, 0x00, 0x00};  // 2 GiB
  decoder.Feed(std::string_view(prefix, 4));
  wire::Envelope got;
  Result<bool> r = decoder.Next(&got);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("exceeds the limit"), std::string::npos);
  EXPECT_LT(decoder.buffered(), 16u);  // nothing was reserved for it
}

TEST(Framing, EmptyAndUnknownMessagesAreRefused) {
  FrameDecoder empty;
  empty.Feed(std::string_view("\0\0\0\0", 4));
  wire::Envelope got;
  EXPECT_FALSE(empty.Next(&got).ok());
  // A well-formed protobuf with only an unknown field: no body.
  FrameDecoder unknown;
  unknown.Feed(std::string_view("\0\0\0\3\xF8\x01\x01", 7));  // field 31 = 1
  Result<bool> r = unknown.Next(&got);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("unknown type"), std::string::npos);
}

TEST(Framing, RandomBytesNeverCrashOrHang) {
  std::mt19937 rng(7);
  int errors = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::string bytes(1 + rng() % 64, '\0');
    for (char& c : bytes) c = static_cast<char>(rng());
    // Small lengths, so the payload is actually parsed.
    if (trial % 2) bytes[0] = bytes[1] = bytes[2] = 0;
    FrameDecoder decoder;
    decoder.Feed(bytes);
    wire::Envelope got;
    for (int i = 0; i < 100; ++i) {
      Result<bool> r = decoder.Next(&got);
      if (!r.ok()) {
        ++errors;
        break;
      }
      if (!*r) break;
    }
  }
  EXPECT_GT(errors, 500);
}

TEST(Framing, OversizedMessageIsNotSent) {
  wire::Envelope e;
  e.mutable_error()->set_message(std::string(kMaxFrameBytes + 1, 'x'));
  std::string out;
  EXPECT_FALSE(AppendFrame(e, &out).ok());
  EXPECT_TRUE(out.empty());
}

}  // namespace
}  // namespace posewatch
