#pragma once
// Writes a Take as BVH text that any reader (Blender included) imports.
// Numbers are written in their shortest exact form, so read -> write -> read
// gives back the same values.

#include <filesystem>
#include <string>

#include "common/skeleton/skeleton.h"
#include "common/util/result.h"

namespace posewatch {

std::string FormatBvhHierarchy(const Skeleton& skeleton);
// A number in its shortest exact form.
void AppendBvhNumber(double v, std::string* out);
// One MOTION line: channel values separated by spaces, ending in '\n'.
void AppendBvhFrame(std::span<const double> values, std::string* out);

std::string FormatBvh(const Take& take);
Status WriteBvhFile(const std::filesystem::path& path, const Take& take);

}  // namespace posewatch
