#include "common/bvh/bvh_reader.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <string>

#include "common/util/file_io.h"

namespace posewatch {
namespace {

constexpr double kMaxFrames = 100'000'000;  // a month at 30 Hz

bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

// Parses one number starting at p; from_chars does not take a leading '+',
// which some exporters write, and does take "nan" and "inf", which no
// motion can hold.
const char* ParseNumber(const char* p, const char* end, double* out) {
  if (p < end && *p == '+') ++p;
  const auto [ptr, ec] = std::from_chars(p, end, *out);
  if (ec != std::errc() || !std::isfinite(*out)) return nullptr;
  return ptr;
}

class Parser {
 public:
  Parser(std::string_view text, std::string_view source) : text_(text), source_(source) {}

  Result<Take> Run() {
    Result<BvhHeader> header = RunHeader();
    if (!header) return header.error();
    if (Status s = ParseMotion(&header->take); !s) return s.error();
    return std::move(header->take);
  }

  Result<BvhHeader> RunHeader() {
    if (text_.find_first_not_of(" \t\r\n") == std::string_view::npos) {
      return Fail(1, "file is empty");
    }
    BvhHeader header;
    if (Status s = ParseHierarchy(&header.take.skeleton); !s) return s.error();
    if (Status s = ParseMotionHeader(&header.take); !s) return s.error();
    header.motion_bytes = std::min(pos_ + 1, text_.size());  // after the line's '\n'
    header.motion_line = line_ + 1;
    header.frames_line = frames_line_;
    return header;
  }

 private:
  Error Fail(int line, const std::string& message) const {
    return Error{std::string(source_) + ":" + std::to_string(line) + ": " + message};
  }

  // Next whitespace-separated token of the hierarchy; empty at end of text.
  std::string_view Token() {
    while (pos_ < text_.size() && (IsSpace(text_[pos_]) || text_[pos_] == '\n')) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    const size_t start = pos_;
    while (pos_ < text_.size() && !IsSpace(text_[pos_]) && text_[pos_] != '\n') ++pos_;
    return text_.substr(start, pos_ - start);
  }

  Result<double> Number(std::string_view what) {
    const std::string_view tok = Token();
    double v = 0;
    const char* end = tok.data() + tok.size();
    if (tok.empty() || ParseNumber(tok.data(), end, &v) != end) {
      return Fail(line_, std::string(what) + ": '" + std::string(tok) + "' is not a number");
    }
    return v;
  }

  Status ParseHierarchy(Skeleton* skeleton) {
    if (Token() != "HIERARCHY") return Fail(line_, "expected HIERARCHY");
    const std::string_view root = Token();
    if (root != "ROOT") return Fail(line_, "expected ROOT, found '" + std::string(root) + "'");
    if (Status s = ParseJoint(skeleton, -1, false); !s) return s;
    skeleton->channel_count = channel_count_;
    return Status::Ok();
  }

  // Called after the ROOT / JOINT / End keyword.
  Status ParseJoint(Skeleton* skeleton, int parent, bool end_site) {
    Joint joint;
    joint.parent = parent;
    joint.is_end_site = end_site;
    const int header_line = line_;
    if (end_site) {
      if (Token() != "Site") return Fail(line_, "expected 'Site' after 'End'");
      joint.name = skeleton->joints[parent].name + "_End";
    } else {
      const std::string_view name = Token();
      if (name.empty() || name == "{") return Fail(line_, "joint without a name");
      joint.name = std::string(name);
    }
    if (const std::string_view t = Token(); t != "{") {
      return Fail(line_,
                  "expected '{' after joint '" + joint.name + "', found '" + std::string(t) + "'");
    }
    bool has_offset = false;
    const int index = static_cast<int>(skeleton->joints.size());
    skeleton->joints.push_back(joint);
    for (;;) {
      const std::string_view t = Token();
      if (t.empty()) {
        return Fail(line_, "unbalanced braces: joint '" + joint.name + "' opened at line " +
                               std::to_string(header_line) + " is never closed");
      }
      if (t == "}") break;
      if (t == "OFFSET") {
        for (int axis = 0; axis < 3; ++axis) {
          Result<double> v = Number("OFFSET of '" + joint.name + "'");
          if (!v) return v.error();
          skeleton->joints[index].offset[axis] = *v;
        }
        has_offset = true;
      } else if (t == "CHANNELS" && !end_site) {
        Result<double> n = Number("CHANNELS count of '" + joint.name + "'");
        if (!n) return n.error();
        if (*n < 0 || *n > 6 || *n != static_cast<int>(*n)) {
          return Fail(line_, "CHANNELS count of '" + joint.name + "' must be 0 to 6");
        }
        Joint& j = skeleton->joints[index];
        j.first_channel = channel_count_;
        for (int c = 0; c < static_cast<int>(*n); ++c) {
          const std::string_view name = Token();
          Result<Channel> ch = ParseChannel(name);
          if (!ch) return ch.error();
          j.channels.push_back(*ch);
        }
        channel_count_ += static_cast<int>(*n);
      } else if ((t == "JOINT" || t == "End") && !end_site) {
        if (!has_offset) return Fail(line_, "joint '" + joint.name + "' has no OFFSET");
        if (Status s = ParseJoint(skeleton, index, t == "End"); !s) return s;
      } else if (t == "MOTION") {
        return Fail(line_, "unbalanced braces: MOTION inside joint '" + joint.name + "'");
      } else {
        return Fail(line_, "unexpected '" + std::string(t) + "' in joint '" + joint.name + "'");
      }
    }
    if (!has_offset) return Fail(line_, "joint '" + joint.name + "' has no OFFSET");
    return Status::Ok();
  }

  Result<Channel> ParseChannel(std::string_view name) {
    if (std::optional<Channel> c = ChannelFromName(name)) return *c;
    return Fail(line_, "unknown channel '" + std::string(name) + "'");
  }

  // Reads "KEY VALUE" where KEY may be two words ("Frame Time:").
  Result<double> HeaderValue(std::string_view first, std::string_view second) {
    std::string_view t = Token();
    if (t == "}") return Fail(line_, "unbalanced braces: unexpected '}'");
    if (t != first) {
      return Fail(line_, "expected '" + std::string(first) + (second.empty() ? "" : " ") +
                             std::string(second) + "', found '" + std::string(t) + "'");
    }
    if (!second.empty() && Token() != second) {
      return Fail(line_, "expected '" + std::string(first) + " " + std::string(second) + "'");
    }
    return Number(std::string(first) + std::string(second));
  }

  Status ParseMotionHeader(Take* take) {
    const std::string_view t = Token();
    if (t == "}") return Fail(line_, "unbalanced braces: unexpected '}' after the root joint");
    if (t != "MOTION") return Fail(line_, "missing MOTION section");
    Result<double> frames = HeaderValue("Frames:", "");
    if (!frames) return frames.error();
    frames_line_ = line_;
    // Checked before the conversion to int, which is undefined out of range.
    if (!(*frames >= 0 && *frames <= kMaxFrames) || *frames != std::floor(*frames)) {
      return Fail(line_, "Frames: must be a whole number from 0 to " + std::to_string(kMaxFrames));
    }
    Result<double> frame_time = HeaderValue("Frame", "Time:");
    if (!frame_time) return frame_time.error();
    if (!(*frame_time > 0)) return Fail(line_, "Frame Time: must be positive");
    take->frame_count = static_cast<int>(*frames);
    take->frame_time = *frame_time;

    // Skip to the end of its line.
    while (pos_ < text_.size() && text_[pos_] != '\n') {
      if (!IsSpace(text_[pos_])) return Fail(line_, "unexpected text after Frame Time:");
      ++pos_;
    }
    return Status::Ok();
  }

  Status ParseMotion(Take* take) {
    const size_t channels = static_cast<size_t>(take->skeleton.channel_count);
    // Every value takes at least two bytes ("0 "): a count far beyond what
    // the rest of the file holds is refused before memory is set aside for
    // it (a near miss is reported below, with the frames found).
    if (static_cast<double>(take->frame_count) *
            static_cast<double>(std::max<size_t>(channels, 1)) * 2 >
        static_cast<double>(text_.size() - pos_) + (16 << 20)) {
      return Fail(line_, "Frames: " + std::to_string(take->frame_count) +
                             " is more than the rest of the file holds");
    }
    take->values.resize(static_cast<size_t>(take->frame_count) * channels);
    double* out = take->values.data();
    int frame = 0;
    const char* p = text_.data() + pos_;
    const char* end = text_.data() + text_.size();
    while (p < end) {
      ++p;  // the '\n' ending the previous line
      ++line_;
      const char* eol = static_cast<const char*>(memchr(p, '\n', static_cast<size_t>(end - p)));
      if (eol == nullptr) eol = end;
      Result<size_t> parsed =
          ParseBvhFrameLine(std::string_view(p, static_cast<size_t>(eol - p)),
                            std::span<double>(out, frame < take->frame_count ? channels : 0));
      if (!parsed) return Fail(line_, parsed.error().message);
      const size_t count = *parsed;
      p = eol;
      if (count == 0) continue;  // blank line
      if (frame >= take->frame_count) {
        return Fail(line_,
                    "more frame lines than 'Frames: " + std::to_string(take->frame_count) + "'");
      }
      if (count != channels) {
        return Fail(line_, "frame " + std::to_string(frame) + " has " + std::to_string(count) +
                               " values, the hierarchy declares " + std::to_string(channels) +
                               " channels");
      }
      out += channels;
      ++frame;
    }
    if (frame != take->frame_count) {
      return Fail(line_, "file ends after " + std::to_string(frame) +
                             " frame lines, 'Frames:' says " + std::to_string(take->frame_count));
    }
    return Status::Ok();
  }

  std::string_view text_;
  std::string_view source_;
  size_t pos_ = 0;
  int line_ = 1;
  int channel_count_ = 0;
  int frames_line_ = 0;
};

}  // namespace

Result<Take> ParseBvh(std::string_view text, std::string_view source_name) {
  return Parser(text, source_name).Run();
}

Result<BvhHeader> ParseBvhHeader(std::string_view text, std::string_view source_name) {
  return Parser(text, source_name).RunHeader();
}

Result<size_t> ParseBvhFrameLine(std::string_view line, std::span<double> out) {
  const char* q = line.data();
  const char* eol = line.data() + line.size();
  size_t count = 0;
  for (;;) {
    while (q < eol && IsSpace(*q)) ++q;
    if (q == eol) return count;
    double v = 0;
    const char* next = ParseNumber(q, eol, &v);
    if (next == nullptr || (next < eol && !IsSpace(*next))) {
      const char* tok_end = q;
      while (tok_end < eol && !IsSpace(*tok_end)) ++tok_end;
      return Error{"value " + std::to_string(count + 1) + ": '" + std::string(q, tok_end) +
                   "' is not a number"};
    }
    if (count < out.size()) out[count] = v;
    ++count;
    q = next;
  }
}

Result<Take> ReadBvhFile(const std::filesystem::path& path) {
  Result<std::string> text = ReadFile(path);
  if (!text) return text.error();
  return ParseBvh(*text, path.string());
}

}  // namespace posewatch
