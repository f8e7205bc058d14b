#include "proto/vmc/vmc_sender.h"

#include <lo/lo.h>

#include <map>

#include <gtest/gtest.h>

#include "common/motion/prepared_take.h"
#include "tests/support/osc_args.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

// What an avatar tool would get: every message of every bundle, by address.
struct Received {
  std::vector<std::pair<std::string, std::vector<float>>> bones;  // /VMC/Ext/Bone/Pos
  int ok = 0, root = 0, times = 0;
  float time = -1;
};

int OnMessage(const char* path, const char* types, lo_arg** argv, int argc, lo_message,
              void* data) {
  auto* r = static_cast<Received*>(data);
  const std::string p = path;
  if (p == "/VMC/Ext/OK" && argc == 1 && types[0] == 'i') r->ok += testing::OscInt(argv[0]) == 1;
  if (p == "/VMC/Ext/T" && argc == 1 && types[0] == 'f')
    ++r->times, r->time = testing::OscFloat(argv[0]);
  if ((p == "/VMC/Ext/Bone/Pos" || p == "/VMC/Ext/Root/Pos") && argc == 8 &&
      std::string(types) == "sfffffff") {
    std::vector<float> v;
    for (int i = 1; i < 8; ++i) v.push_back(testing::OscFloat(argv[i]));
    if (p == "/VMC/Ext/Root/Pos") {
      ++r->root;
    } else {
      r->bones.emplace_back(testing::OscString(argv[0]), v);
    }
  }
  return 0;
}

class Vmc : public ::testing::Test {
 protected:
  void SetUp() override {
    Result<std::vector<SkeletonMapping>> mappings = LoadMappings(testing::SkeletonDir());
    ASSERT_TRUE(mappings.ok()) << mappings.error().message;
    mappings_ = std::move(*mappings);
    Result<PreparedTake> take =
        PrepareTake(testing::MocapDir() / "xia" / "old_13_000.bvh", mappings_, 30);
    ASSERT_TRUE(take.ok()) << take.error().message;
    take_ = std::move(*take);
    info_.skeleton = take_.take.skeleton;
    info_.metres_per_unit = take_.mapping->metres_per_unit;
    info_.name = take_.mapping->name;
    info_.humanoid = take_.joints.humanoid;
    server_ = lo_server_new(nullptr, nullptr);  // any free UDP port
    ASSERT_NE(server_, nullptr);
    lo_server_add_method(server_, nullptr, nullptr, OnMessage, &received_);
  }
  void TearDown() override {
    if (server_) lo_server_free(server_);
  }
  // By name: resolved once, to IPv4, where the receiver listens.
  std::string Address() const { return "localhost:" + std::to_string(lo_server_get_port(server_)); }
  // Receives until the bundle of a pose is in (or a second has passed).
  void Receive() {
    for (int i = 0; i < 100 && received_.times == 0; ++i) lo_server_recv_noblock(server_, 10);
  }

  std::vector<SkeletonMapping> mappings_;
  PreparedTake take_;
  SkeletonInfo info_;
  lo_server server_ = nullptr;
  Received received_;
};

TEST_F(Vmc, APoseArrivesAsUnityHumanoidBonesRelativeToTheirHumanoidParents) {
  const int f = take_.track.frame_count / 2;
  const std::span<const glm::dquat> local = take_.track.Rotations(f);
  const glm::dvec3 root = take_.global.Position(f, 0) * info_.metres_per_unit;
  wire::PoseFrame pose;
  PoseToWire(root, local, &pose);
  pose.set_time(12.5);

  Result<std::unique_ptr<VmcSender>> vmc = VmcSender::Open(Address());
  ASSERT_TRUE(vmc.ok()) << vmc.error().message;
  ASSERT_TRUE((*vmc)->Send(info_, pose).ok());
  Receive();

  EXPECT_EQ(received_.ok, 1);
  EXPECT_EQ(received_.root, 1);
  EXPECT_FLOAT_EQ(received_.time, 12.5f);
  // Every [humanoid] entry of skeletons/cmu31.toml, once.
  std::map<std::string, std::vector<float>> bones(received_.bones.begin(), received_.bones.end());
  EXPECT_EQ(received_.bones.size(), take_.mapping->humanoid.size());
  EXPECT_EQ(bones.size(), take_.mapping->humanoid.size());
  for (const auto& [bone, joint] : take_.mapping->humanoid)
    EXPECT_EQ(bones.count(bone), 1u) << bone;

  // Composing the received local rotations down the humanoid chain gives each
  // bone's rotation in the room, as the take has it (in Unity's frame), the
  // joints between humanoid bones (LowerBack's parent Hips, LHipJoint) folded in.
  const auto quat = [&](const std::string& bone) {
    const std::vector<float>& v = bones.at(bone);
    return glm::dquat(v[6], v[3], v[4], v[5]);
  };
  const auto unity = [](const glm::dquat& q) { return glm::dquat(q.w, q.x, -q.y, -q.z); };
  const auto global = [&](const char* joint) {
    return unity(take_.global.Rotation(f, take_.take.skeleton.Find(joint)));
  };
  const auto near = [](const glm::dquat& a, const glm::dquat& b) {
    return std::abs(glm::dot(a, b)) > 1 - 1e-5;
  };
  EXPECT_TRUE(near(quat("Hips"), global("Hips")));
  EXPECT_TRUE(near(quat("Hips") * quat("LeftUpperLeg") * quat("LeftLowerLeg"), global("LeftLeg")));
  EXPECT_TRUE(near(quat("Hips") * quat("Spine") * quat("Chest") * quat("UpperChest") *
                       quat("LeftShoulder") * quat("LeftUpperArm") * quat("LeftLowerArm") *
                       quat("LeftHand"),
                   global("LeftHand")));
  // The hips stand where the root is, x mirrored.
  const std::vector<float>& hips = bones.at("Hips");
  EXPECT_NEAR(hips[0], -root.x, 1e-5);
  EXPECT_NEAR(hips[1], root.y, 1e-5);
  EXPECT_NEAR(hips[2], root.z, 1e-5);
  // A bone's position is its offset from its humanoid parent, in metres.
  const std::vector<float>& knee = bones.at("LeftLowerLeg");
  const Joint& leg = take_.take.skeleton.joints[take_.take.skeleton.Find("LeftLeg")];
  EXPECT_NEAR(glm::length(glm::dvec3(knee[0], knee[1], knee[2])),
              glm::length(leg.offset) * info_.metres_per_unit, 1e-5);
}

TEST_F(Vmc, ASkeletonWithoutHumanoidBonesIsNamedAndBadAddressesRefused) {
  info_.humanoid.clear();
  Result<std::unique_ptr<VmcSender>> vmc = VmcSender::Open(Address());
  ASSERT_TRUE(vmc.ok()) << vmc.error().message;
  wire::PoseFrame pose;
  PoseToWire({0, 1, 0}, take_.track.Rotations(0), &pose);
  const Status s = (*vmc)->Send(info_, pose);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("[humanoid]"), std::string::npos) << s.error().message;
  EXPECT_TRUE((*vmc)->Send(info_, pose).ok());  // said once, then quiet

  Result<std::unique_ptr<VmcSender>> named = VmcSender::Open("localhost");
  ASSERT_TRUE(named.ok()) << named.error().message;
  EXPECT_EQ((*named)->address(), "127.0.0.1:39539");  // IPv4, as avatar tools listen
  Result<std::unique_ptr<VmcSender>> v6 = VmcSender::Open("[::1]:9000");
  ASSERT_TRUE(v6.ok()) << v6.error().message;
  EXPECT_EQ((*v6)->address(), "[::1]:9000");
  for (const char* bad : {"localhost:0", "localhost:65536", "localhost:x", ":39539", "[::1",
                          "no-such-host.invalid"}) {
    EXPECT_FALSE(VmcSender::Open(bad).ok()) << bad;
  }
}

// The cc-base rig (shared/mocap/cmu-cc) has every bone along local +Y at
// rest: rotations from there would lay an avatar down. It is refused, named.
TEST_F(Vmc, ARigThatIsNotInATPoseAtRestIsRefused) {
  Result<PreparedTake> cc =
      PrepareTake(testing::MocapDir() / "cmu-cc" / "005_01.bvh", mappings_, 30);
  ASSERT_TRUE(cc.ok()) << cc.error().message;
  SkeletonInfo info;
  info.skeleton = cc->take.skeleton;
  info.name = cc->mapping->name;
  info.humanoid = cc->joints.humanoid;
  Result<VmcPose> pose = VmcPose::Create(info);
  ASSERT_FALSE(pose.ok());
  EXPECT_NE(pose.error().message.find("'cc-base' is not in a T-pose at rest"), std::string::npos)
      << pose.error().message;
  EXPECT_TRUE(VmcPose::Create(info_).ok());  // cmu31 is
}

}  // namespace
}  // namespace posewatch
