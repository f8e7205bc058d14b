#include "proto/vmc/vmc_sender.h"

#include <lo/lo.h>

#include <algorithm>
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "common/motion/body_kinematics.h"
#include "common/motion/prepared_take.h"
#include "common/skeleton/t_pose.h"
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

// The skeleton a server sends, with the T-pose it makes from its database's
// mean pose; here the mean pose of NEUTRAL, another take of the same rig.
SkeletonInfo InfoOf(const PreparedTake& take, const PreparedTake& neutral) {
  SkeletonInfo info;
  if (!take.mapping || !neutral.mapping) return info;  // not prepared: said by Prepare
  info.skeleton = take.take.skeleton;
  info.metres_per_unit = take.mapping->metres_per_unit;
  info.name = take.mapping->name;
  info.humanoid = take.joints.humanoid;
  PoseAverage mean;
  std::vector<glm::dquat> pose;
  for (int f = 0; f < neutral.track.frame_count; ++f) {
    const std::span<const glm::dquat> r = neutral.track.Rotations(f);
    pose.assign(r.begin(), r.end());
    const glm::dquat heading =
        HeadingOf(neutral.global.Position(f, neutral.joints.left_hip),
                  neutral.global.Position(f, neutral.joints.right_hip), neutral.mapping->up);
    pose[0] = glm::inverse(heading) * pose[0];
    mean.Add(pose);
  }
  Result<std::vector<glm::dquat>> t_pose =
      MakeTPose(info.skeleton, info.humanoid, mean.Mean(), take.mapping->up);
  if (t_pose) info.t_pose = std::move(*t_pose);
  return info;
}

glm::dquat Unity(const glm::dquat& q) {
  return {q.w, q.x, -q.y, -q.z};
}

class Vmc : public ::testing::Test {
 protected:
  void SetUp() override {
    Result<std::vector<SkeletonMapping>> mappings = LoadMappings(testing::SkeletonDir());
    ASSERT_TRUE(mappings.ok()) << mappings.error().message;
    mappings_ = std::move(*mappings);
    take_ = Prepare("xia/old_13_000.bvh");
    info_ = InfoOf(take_, Prepare("xia/depressed_13_000.bvh"));
    ASSERT_FALSE(info_.t_pose.empty());
    server_ = lo_server_new(nullptr, nullptr);  // any free UDP port
    ASSERT_NE(server_, nullptr);
    lo_server_add_method(server_, nullptr, nullptr, OnMessage, &received_);
  }
  void TearDown() override {
    if (server_) lo_server_free(server_);
  }
  PreparedTake Prepare(const char* file) {
    Result<PreparedTake> take = PrepareTake(testing::MocapDir() / file, mappings_, 30);
    EXPECT_TRUE(take.ok()) << file << ": " << take.error().message;
    return take ? std::move(*take) : PreparedTake{};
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
  // bone's rotation in the room from its T-pose, as the take has it (in
  // Unity's frame), the joints between humanoid bones (LowerBack's parent
  // Hips, LHipJoint) folded in.
  const auto quat = [&](const std::string& bone) {
    const std::vector<float>& v = bones.at(bone);
    return glm::dquat(v[6], v[3], v[4], v[5]);
  };
  Result<VmcPose> reference = VmcPose::Create(info_);
  ASSERT_TRUE(reference.ok()) << reference.error().message;
  const auto global = [&](const char* joint) {
    const int j = take_.take.skeleton.Find(joint);
    return Unity(take_.global.Rotation(f, j) * glm::inverse(reference->t_pose(j)));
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

// Each rig's T-pose is made from its mean pose, whatever its rest is: cmu31
// stands in a T-pose at rest, cc-base and bandai have every bone along one
// axis, each bone turned its own way. In a walk, an avatar driven from any
// of them stands: the trunk up, the legs down with the knees to the front,
// the feet near flat, the arms down.
TEST_F(Vmc, APersonWalkingStandsUpInEveryRig) {
  for (const auto& [file, neutral] : std::vector<std::pair<const char*, const char*>>{
           {"xia/neutral_01_000.bvh", "xia/neutral_16_000.bvh"},
           {"cmu-cc/002_01.bvh", "cmu-cc/002_05.bvh"},
           {"bandai/dataset-1/dataset-1_walk_normal_001.bvh",
            "bandai/dataset-1/dataset-1_walk_active_002.bvh"}}) {
    SCOPED_TRACE(file);
    const PreparedTake take = Prepare(file);
    const SkeletonInfo info = InfoOf(take, Prepare(neutral));
    ASSERT_FALSE(info.t_pose.empty());
    Result<VmcPose> vmc = VmcPose::Create(info);
    ASSERT_TRUE(vmc.ok()) << vmc.error().message;
    // Each bone's humanoid parent, as a receiver composes them.
    std::map<std::string, std::string> parent;
    for (size_t j = 0; j < info.humanoid.size(); ++j) {
      if (info.humanoid[j].empty()) continue;
      int p = info.skeleton.joints[j].parent;
      while (p >= 0 && info.humanoid[p].empty()) p = info.skeleton.joints[p].parent;
      if (p >= 0) parent[info.humanoid[j]] = info.humanoid[p];
    }
    // Per check, over every frame: how far the bone's direction is from where a standing person has
    // it.
    std::map<std::string, std::vector<double>> degrees;
    for (int f = 0; f < take.track.frame_count; ++f) {
      const std::vector<VmcBone>& bones =
          vmc->Compute(take.global.Position(f, 0) * info.metres_per_unit, take.track.Rotations(f));
      ASSERT_FALSE(bones.empty());
      std::map<std::string, glm::dquat> room;  // Unity's frame, from the T-pose
      for (const VmcBone& b : bones) {
        const auto p = parent.find(b.name);
        room[b.name] = (p == parent.end() ? glm::dquat(1, 0, 0, 0) : room.at(p->second)) *
                       glm::dquat(b.rotation);
      }
      // Facing +z: the hips' turn about up taken out.
      const glm::dvec3 facing = room.at("Hips") * glm::dvec3(0, 0, 1);
      const glm::dquat turn = glm::angleAxis(-std::atan2(facing.x, facing.z), glm::dvec3(0, 1, 0));
      const auto angle = [&](const char* bone, const char* what, glm::dvec3 axis,
                             glm::dvec3 expected) {
        if (!room.count(bone)) return;
        const glm::dvec3 d = turn * room.at(bone) * axis;
        degrees[std::string(bone) + " " + what].push_back(
            glm::degrees(std::acos(std::clamp(glm::dot(d, expected), -1.0, 1.0))));
      };
      const glm::dvec3 up(0, 1, 0), down(0, -1, 0), front(0, 0, 1);
      for (const char* trunk : {"Hips", "Spine", "Chest", "Neck", "Head"}) {
        angle(trunk, "up", up, up);
      }
      for (const char* leg : {"LeftUpperLeg", "RightUpperLeg", "LeftLowerLeg", "RightLowerLeg"}) {
        angle(leg, "down", down, down);
        angle(leg, "front", front, front);  // a leg turned half round fails here
      }
      for (const char* foot : {"LeftFoot", "RightFoot"}) angle(foot, "top", up, up);
      // Unity's x is the body's right: the left arm's T-pose points -x.
      angle("LeftUpperArm", "arm", {-1, 0, 0}, down);
      angle("RightUpperArm", "arm", {1, 0, 0}, down);
    }
    ASSERT_FALSE(degrees.empty());
    for (auto& [check, values] : degrees) {
      std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
      const double median = values[values.size() / 2];
      // A walk swings the limbs by 20-30 degrees, the feet more, the trunk
      // little; a bone turned the wrong way is 90-180 off.
      const bool limb =
          check.find("Leg") != std::string::npos || check.find("Arm") != std::string::npos;
      const double limit = limb ? 40 : check.find("Foot") != std::string::npos ? 35 : 20;
      EXPECT_LT(median, limit) << check;
    }
  }
}

// A skeleton from an older server has no T-pose: said, not guessed.
TEST_F(Vmc, ASkeletonWithoutATPoseIsRefusedNamed) {
  SkeletonInfo old = info_;
  old.t_pose.clear();
  Result<VmcPose> pose = VmcPose::Create(old);
  ASSERT_FALSE(pose.ok());
  EXPECT_NE(pose.error().message.find("without a T-pose"), std::string::npos)
      << pose.error().message;
  // A viewer's sender takes the T-pose up once the server sends one (a
  // server upgraded under a running viewer).
  Result<std::unique_ptr<VmcSender>> vmc = VmcSender::Open(Address());
  ASSERT_TRUE(vmc.ok()) << vmc.error().message;
  wire::PoseFrame frame;
  PoseToWire({0, 1, 0}, take_.track.Rotations(0), &frame);
  EXPECT_FALSE((*vmc)->Send(old, frame).ok());
  EXPECT_TRUE((*vmc)->Send(info_, frame).ok());
  Receive();
  EXPECT_EQ(received_.bones.size(), take_.mapping->humanoid.size());
}

}  // namespace
}  // namespace posewatch
