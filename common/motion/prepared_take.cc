#include "common/motion/prepared_take.h"

#include "common/bvh/bvh_reader.h"
#include "common/math/rotation.h"

namespace posewatch {

std::pair<int, int> LongestContinuousRun(const Take& take, double metres_per_unit) {
  const PoseTrack track = ToPoseTrack(take);  // the root's local transform is its global one
  const double max_step = kMaxRootSpeed * take.frame_time / metres_per_unit;
  const double max_turn = kMaxRootTurnRate * take.frame_time;
  std::pair<int, int> best{0, std::min(take.frame_count, 1)};
  int begin = 0;
  for (int f = 1; f <= take.frame_count; ++f) {
    const bool cut =
        f == take.frame_count ||
        glm::length(track.Translations(f)[0] - track.Translations(f - 1)[0]) > max_step ||
        AngleBetween(track.Rotations(f)[0], track.Rotations(f - 1)[0]) > max_turn;
    if (!cut) continue;
    if (f - begin > best.second - best.first) best = {begin, f};
    begin = f;
  }
  return best;
}

Result<PreparedTake> PrepareTake(const Take& source, const std::string& name,
                                 const std::vector<SkeletonMapping>& mappings, double rate) {
  Result<const SkeletonMapping*> mapping = FindMapping(mappings, source.skeleton, name);
  if (!mapping) return mapping.error();
  PreparedTake out;
  out.file = name;
  out.mapping = *mapping;
  Result<Take> rooted = Reroot(source, out.mapping->root);
  if (!rooted) return WithContext(name, rooted.error());
  Result<JointMap> joints = ResolveMapping(*out.mapping, rooted->skeleton);
  if (!joints) return WithContext(name, joints.error());
  out.joints = *joints;
  out.take = std::move(rooted).value();

  const auto [begin, end] = LongestContinuousRun(out.take, out.mapping->metres_per_unit);
  out.first_source_frame = begin;
  out.dropped_frames = out.take.frame_count - (end - begin);
  if (out.dropped_frames > 0) {
    const size_t c = static_cast<size_t>(out.take.skeleton.channel_count);
    out.take.values.erase(out.take.values.begin() + end * c, out.take.values.end());
    out.take.values.erase(out.take.values.begin(), out.take.values.begin() + begin * c);
    out.take.frame_count = end - begin;
  }
  if (out.take.frame_count < 2) return Error{name + ": a take needs 2 frames or more"};
  out.rate = rate;
  out.track = Resample(ToPoseTrack(out.take), rate);
  out.global = ComputeGlobalTrack(out.take.skeleton, out.track);
  return out;
}

Result<PreparedTake> PrepareTake(const std::filesystem::path& file,
                                 const std::vector<SkeletonMapping>& mappings, double rate) {
  Result<Take> take = ReadBvhFile(file);
  if (!take) return take.error();
  return PrepareTake(*take, file.string(), mappings, rate);
}

}  // namespace posewatch
