#include "common/skeleton/skeleton_mapping.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "common/motion/pose_track.h"
#include "common/skeleton/forward_kinematics.h"
#include "common/skeleton/humanoid_bones.h"
#include "common/util/toml_text.h"

namespace posewatch {
namespace {

Result<double> ParseUnit(const toml::node* node, const std::string& where) {
  if (node == nullptr) return Error{where + ": missing 'unit'"};
  if (const auto* s = node->as_string()) {
    const std::string& u = s->get();
    if (u == "m") return 1.0;
    if (u == "cm") return 0.01;
    if (u == "mm") return 0.001;
    if (u == "inch") return 0.0254;
    return Error{where + ": unit '" + u + "' is not one of m, cm, mm, inch or a number"};
  }
  if (std::optional<double> v = node->value<double>(); v && *v > 0) return *v;
  return Error{where + ": 'unit' must be a name or a positive number of metres"};
}

Result<std::string> RequiredString(const toml::table& t, std::string_view table,
                                   std::string_view key, const std::string& where) {
  const toml::node* node =
      table.empty() ? t.get(key) : t.at_path(std::string(table) + "." + std::string(key)).node();
  const std::string field =
      table.empty() ? std::string(key) : std::string(table) + "." + std::string(key);
  if (node == nullptr) return Error{where + ": missing '" + field + "'"};
  if (!node->is_string()) return Error{where + ": '" + field + "' must be a string"};
  return node->as_string()->get();
}

Result<std::vector<std::string>> StringArray(const toml::table& t, std::string_view path,
                                             const std::string& where) {
  const toml::array* a = t.at_path(path).as_array();
  if (a == nullptr) return Error{where + ": missing array '" + std::string(path) + "'"};
  std::vector<std::string> out;
  for (const toml::node& n : *a) {
    if (!n.is_string()) return Error{where + ": '" + std::string(path) + "' must hold strings"};
    out.push_back(n.as_string()->get());
  }
  return out;
}

// A site is a joint's name (the remote sits on that joint) or a table
// { segment, toward, along, offset } (see SitePlacement).
Result<SitePlacement> ParseSite(const toml::table& t, std::string_view key,
                                const std::string& where) {
  const std::string field = "sites." + std::string(key);
  const toml::node* node = t.at_path(field).node();
  if (node == nullptr) return Error{where + ": missing '" + field + "'"};
  const std::string at =
      where + ":" + std::to_string(node->source().begin.line) + ": '" + field + "'";
  SitePlacement p;
  p.line = static_cast<int>(node->source().begin.line);
  if (const auto* name = node->as_string()) {
    p.segment = name->get();
    if (p.segment.empty()) return Error{at + " names no joint"};
    return p;
  }
  const toml::table* table = node->as_table();
  if (table == nullptr) return Error{at + " must be a joint's name or a table"};
  for (const auto& [k, v] : *table) {
    if (k != "segment" && k != "toward" && k != "along" && k != "offset") {
      return Error{at + ": unknown key '" + std::string(k.str()) +
                   "' (known: segment, toward, along, offset)"};
    }
  }
  const auto* segment = table->get_as<std::string>("segment");
  if (segment == nullptr || segment->get().empty()) {
    return Error{at + " needs 'segment', a joint's name"};
  }
  p.segment = segment->get();
  const toml::node* toward = table->get("toward");
  const toml::node* along = table->get("along");
  if ((toward == nullptr) != (along == nullptr)) {
    return Error{at + ": 'toward' and 'along' go together"};
  }
  if (toward != nullptr) {
    if (!toward->is_string() || toward->as_string()->get().empty()) {
      return Error{at + ": 'toward' must be a joint's name"};
    }
    p.toward = toward->as_string()->get();
    if (p.toward == p.segment) return Error{at + ": 'toward' is the segment itself"};
    const std::optional<double> a = along->value<double>();
    if (!a || !(*a >= 0.0 && *a <= 1.0)) {
      return Error{at + ": 'along' must be a number from 0 to 1 (the fraction of the way)"};
    }
    p.along = *a;
  }
  if (const toml::node* offset = table->get("offset")) {
    const toml::array* xyz = offset->as_array();
    if (xyz == nullptr || xyz->size() != 3) {
      return Error{at + ": 'offset' must be [x, y, z] in the file's unit"};
    }
    for (int i = 0; i < 3; ++i) {
      const std::optional<double> v = xyz->get(i)->value<double>();
      if (!v || !std::isfinite(*v)) return Error{at + ": 'offset' must hold 3 finite numbers"};
      p.offset[i] = *v;
    }
  }
  return p;
}

}  // namespace

std::vector<std::string> SkeletonMapping::NamedJoints() const {
  std::vector<std::string> out = {root,     left_hip,   right_hip, left_foot,
                                  left_toe, right_foot, right_toe};
  for (const SitePlacement& p : sites) {
    out.push_back(p.segment);
    if (!p.toward.empty()) out.push_back(p.toward);
  }
  out.insert(out.end(), evaluation_joints.begin(), evaluation_joints.end());
  out.insert(out.end(), angle_joints.begin(), angle_joints.end());
  return out;
}

Result<SkeletonMapping> ParseMapping(std::string_view text, const std::filesystem::path& file) {
  const std::string where = file.string();
  Result<toml::table> parsed = ParseToml(text, where);
  if (!parsed) return parsed.error();
  toml::table& t = *parsed;
  SkeletonMapping m;
  m.file = file;
  Result<std::string> name = RequiredString(t, "", "name", where);
  if (!name) return name.error();
  m.name = *name;
  Result<double> unit = ParseUnit(t.get("unit"), where);
  if (!unit) return unit.error();
  m.metres_per_unit = *unit;
  Result<std::string> up = RequiredString(t, "", "up", where);
  if (!up) return up.error();
  if (*up == "y") {
    m.up = {0, 1, 0};
  } else if (*up == "z") {
    m.up = {0, 0, 1};
  } else {
    return Error{where + ": up must be \"y\" or \"z\", not \"" + *up + "\""};
  }
  const auto required = [&](std::string_view table, std::string_view key, std::string* out) {
    Result<std::string> v = RequiredString(t, table, key, where);
    if (v) *out = *v;
    return v ? Status::Ok() : Status(v.error());
  };
  if (Status s = required("", "root", &m.root); !s) return s.error();
  for (int i = 0; i < kSensorSiteCount; ++i) {
    Result<SitePlacement> site = ParseSite(t, SiteName(static_cast<SensorSite>(i)), where);
    if (!site) return site.error();
    m.sites[i] = *site;
  }
  for (auto [table, key, out] : {std::tuple{"heading", "left_hip", &m.left_hip},
                                 {"heading", "right_hip", &m.right_hip},
                                 {"contact", "left_foot", &m.left_foot},
                                 {"contact", "left_toe", &m.left_toe},
                                 {"contact", "right_foot", &m.right_foot},
                                 {"contact", "right_toe", &m.right_toe}}) {
    if (Status s = required(table, key, out); !s) return s.error();
  }
  Result<std::vector<std::string>> eval = StringArray(t, "evaluation.joints", where);
  if (!eval) return eval.error();
  m.evaluation_joints = *eval;
  Result<std::vector<std::string>> angle = StringArray(t, "evaluation.angle_joints", where);
  if (!angle) return angle.error();
  m.angle_joints = *angle;
  if (m.evaluation_joints.empty()) return Error{where + ": evaluation.joints is empty"};
  if (const toml::node* h = t.get("humanoid")) {
    const toml::table* bones = h->as_table();
    if (bones == nullptr) return Error{where + ": 'humanoid' must be a table"};
    for (const auto& [key, node] : *bones) {
      const std::string field = "humanoid." + std::string(key.str());
      const int line = static_cast<int>(node.source().begin.line);
      if (!IsHumanoidBone(key.str())) {
        return Error{where + ":" + std::to_string(line) + ": '" + field +
                     "' is not a Unity HumanBodyBones name"};
      }
      if (!node.is_string()) {
        return Error{where + ":" + std::to_string(line) + ": '" + field + "' must be a string"};
      }
      m.humanoid.emplace_back(std::string(key.str()), node.as_string()->get());
    }
  }
  return m;
}

Result<SkeletonMapping> LoadMapping(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) return Error{file.string() + ": cannot open skeleton mapping"};
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ParseMapping(text, file);
}

Result<std::vector<SkeletonMapping>> LoadMappings(const std::filesystem::path& dir) {
  std::error_code ec;
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".toml") files.push_back(e.path());
  }
  if (ec) return Error{dir.string() + ": cannot list skeleton mappings: " + ec.message()};
  std::sort(files.begin(), files.end());
  std::vector<SkeletonMapping> out;
  for (const auto& f : files) {
    Result<SkeletonMapping> m = LoadMapping(f);
    if (!m) return m.error();
    out.push_back(std::move(m).value());
  }
  if (out.empty()) return Error{dir.string() + ": no skeleton mapping (*.toml) found"};
  return out;
}

Result<const SkeletonMapping*> FindMapping(const std::vector<SkeletonMapping>& mappings,
                                           const Skeleton& skeleton, std::string_view source) {
  for (const SkeletonMapping& m : mappings) {
    const std::vector<std::string> names = m.NamedJoints();
    if (std::all_of(names.begin(), names.end(),
                    [&](const std::string& n) { return skeleton.Find(n) >= 0; })) {
      return &m;
    }
  }
  std::string known;
  for (const SkeletonMapping& m : mappings) known += (known.empty() ? "" : ", ") + m.name;
  return Error{std::string(source) + ": no skeleton mapping fits this skeleton (tried " + known +
               "); write one in skeletons/ for its joints: " + skeleton.JointList()};
}

Result<JointMap> ResolveMapping(const SkeletonMapping& m, const Skeleton& s) {
  std::string missing;
  const auto find = [&](const std::string& name) {
    const int j = s.Find(name);
    if (j < 0) missing += (missing.empty() ? "" : ", ") + name;
    return j;
  };
  JointMap out;
  out.root = find(m.root);
  for (int i = 0; i < kSensorSiteCount; ++i) {
    const SitePlacement& p = m.sites[i];
    out.sites[i] = find(p.segment);
    out.site_offsets[i] = p.offset;
    if (p.toward.empty() || out.sites[i] < 0) continue;
    const int toward = find(p.toward);
    if (toward < 0) continue;
    // The rest pose's path down from the segment: BVH rests have no
    // rotations, so its offsets are already in the segment's frame. The
    // point is then rigid on the segment, whatever joints lie between.
    glm::dvec3 path(0.0);
    int j = toward;
    for (; j >= 0 && j != out.sites[i]; j = s.joints[j].parent) path += s.joints[j].offset;
    if (j < 0) {
      return Error{m.file.string() + ":" + std::to_string(p.line) + ": sites." +
                   std::string(SiteName(static_cast<SensorSite>(i))) + ": '" + p.toward +
                   "' is not below segment '" + p.segment + "'"};
    }
    out.site_offsets[i] += p.along * path;
  }
  out.left_hip = find(m.left_hip);
  out.right_hip = find(m.right_hip);
  out.left_foot = find(m.left_foot);
  out.left_toe = find(m.left_toe);
  out.right_foot = find(m.right_foot);
  out.right_toe = find(m.right_toe);
  for (const std::string& n : m.evaluation_joints) out.evaluation_joints.push_back(find(n));
  for (const std::string& n : m.angle_joints) out.angle_joints.push_back(find(n));
  out.humanoid.assign(s.joints.size(), "");
  // Optional: a rig without some of them (fingers, eyes) still fits.
  for (const auto& [bone, joint] : m.humanoid) {
    const int j = s.Find(joint);
    if (j < 0) continue;
    if (!out.humanoid[j].empty()) {
      return Error{m.file.string() + ": joint '" + joint + "' is both humanoid." + out.humanoid[j] +
                   " and humanoid." + bone};
    }
    out.humanoid[j] = bone;
  }
  if (!missing.empty()) {
    return Error{m.file.string() + ": joints not in the skeleton: " + missing};
  }
  if (out.root != 0) {
    return Error{m.file.string() + ": root '" + m.root + "' is not the skeleton's root"};
  }
  return out;
}

Result<Take> Reroot(const Take& take, std::string_view root) {
  const Skeleton& s = take.skeleton;
  const int r = s.Find(root);
  if (r < 0) return Error{"root joint '" + std::string(root) + "' is not in the skeleton"};
  if (r == 0) return take;

  // The new joint list: R and its descendants, in the original order.
  std::vector<int> new_index(s.joints.size(), -1);
  Skeleton out;
  for (size_t j = r; j < s.joints.size(); ++j) {
    const bool inside =
        static_cast<int>(j) == r || (s.joints[j].parent >= 0 && new_index[s.joints[j].parent] >= 0);
    if (!inside) continue;
    new_index[j] = static_cast<int>(out.joints.size());
    Joint joint = s.joints[j];
    joint.parent = static_cast<int>(j) == r ? -1 : new_index[joint.parent];
    if (static_cast<int>(j) == r) {
      std::vector<Channel> channels = {Channel::kXposition, Channel::kYposition,
                                       Channel::kZposition};
      for (Channel c : joint.channels) {
        if (IsRotation(c)) channels.push_back(c);
      }
      if (channels.size() == 3) {
        channels.insert(channels.end(),
                        {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation});
      }
      joint.channels = channels;
    }
    joint.first_channel = out.channel_count;
    out.channel_count += static_cast<int>(joint.channels.size());
    out.joints.push_back(joint);
  }

  const PoseTrack track = ToPoseTrack(take);
  const GlobalTrack global = ComputeGlobalTrack(s, track);
  Take result;
  result.skeleton = out;
  result.frame_time = take.frame_time;
  result.frame_count = take.frame_count;
  result.values.resize(static_cast<size_t>(result.frame_count) * out.channel_count);
  std::vector<glm::dquat> rotations(out.joints.size());
  std::vector<glm::dvec3> translations(out.joints.size());
  for (int f = 0; f < take.frame_count; ++f) {
    for (size_t j = 0; j < s.joints.size(); ++j) {
      if (new_index[j] < 0) continue;
      const bool is_root = static_cast<int>(j) == r;
      rotations[new_index[j]] = is_root ? global.Rotation(f, r) : track.Rotations(f)[j];
      translations[new_index[j]] = is_root ? global.Position(f, r) : track.Translations(f)[j];
    }
    ToChannels(out, rotations, translations, result.Frame(f));
  }
  return result;
}

}  // namespace posewatch
