#pragma once
// Unity's HumanBodyBones, by name: the bones avatar tools (VMC, VRM) know.
// A skeleton mapping's [humanoid] table names the joint that is each one.

#include <string_view>

namespace posewatch {

bool IsHumanoidBone(std::string_view name);

}  // namespace posewatch
