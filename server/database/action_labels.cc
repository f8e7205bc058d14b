#include "server/database/action_labels.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <regex>

namespace posewatch {
namespace {

struct Rule {
  std::string_view keyword;
  std::string_view label;
};

// Keywords are matched as word prefixes in the lower-cased description.
constexpr Rule kRules[] = {
    {"walk", "walk"},    {"step", "walk"},      {"stroll", "walk"},    {"march", "walk"},
    {"run", "run"},      {"jog", "run"},        {"dash", "run"},       {"sprint", "run"},
    {"sit", "sit"},      {"chair", "sit"},      {"stool", "sit"},      {"lie", "lie"},
    {"lying", "lie"},    {"lay", "lie"},        {"lift", "lift"},      {"scoop", "lift"},
    {"pick up", "lift"}, {"carry", "lift"},     {"bend over", "lift"}, {"box", "box"},
    {"punch", "box"},    {"strike", "box"},     {"kick", "box"},       {"slash", "box"},
    {"sword", "box"},    {"jump", "jump"},      {"hop", "jump"},       {"leap", "jump"},
    {"climb", "climb"},  {"upstairs", "climb"}, {"stairs", "climb"},   {"dance", "dance"},
    {"wave", "wave"},    {"bye", "wave"},       {"raise-up", "reach"}, {"reach", "reach"},
    {"bow", "bow"},
};

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool WordStart(const std::string& text, size_t at) {
  return at == 0 || !std::isalpha(static_cast<unsigned char>(text[at - 1]));
}

// Splits one CSV line with double-quoted fields.
std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (char c : line) {
    if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      out.emplace_back();
    } else if (c != '\r') {
      out.back() += c;
    }
  }
  return out;
}

}  // namespace

const std::vector<std::string>& ActionLabels() {
  static const std::vector<std::string> labels = [] {
    std::vector<std::string> out;
    for (const Rule& r : kRules) {
      if (std::find(out.begin(), out.end(), r.label) == out.end()) out.emplace_back(r.label);
    }
    out.emplace_back("other");
    return out;
  }();
  return labels;
}

std::string LabelFromDescription(std::string_view description) {
  const std::string text = Lower(description);
  size_t best = std::string::npos;
  std::string_view label = "other";
  for (const Rule& r : kRules) {
    for (size_t at = text.find(r.keyword); at != std::string::npos;
         at = text.find(r.keyword, at + 1)) {
      if (!WordStart(text, at)) continue;
      if (at < best) {
        best = at;
        label = r.label;
      }
      break;
    }
  }
  return std::string(label);
}

Result<TakeDescriptions> TakeDescriptions::Load(const std::vector<std::filesystem::path>& folders) {
  TakeDescriptions out;
  // A take given as a file is described by the tables beside it.
  std::vector<std::filesystem::path> unique;
  for (const auto& given : folders) {
    std::error_code ec;
    const std::filesystem::path folder =
        std::filesystem::is_regular_file(given, ec) ? given.parent_path() : given;
    if (std::find(unique.begin(), unique.end(), folder) == unique.end()) unique.push_back(folder);
  }
  for (const auto& folder : unique) {
    std::error_code ec;
    for (auto it = std::filesystem::recursive_directory_iterator(folder, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (name.size() > 17 && name.ends_with("_descriptions.csv")) {
        if (Status s = out.ReadCsv(it->path()); !s) return s.error();
      }
    }
    if (ec) return Error{folder.string() + ": " + ec.message()};
  }
  std::sort(out.files_.begin(), out.files_.end());
  return out;
}

Status TakeDescriptions::ReadCsv(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) return Error{file.string() + ": cannot open"};
  files_.push_back(file);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line_no == 1 || line.empty()) continue;  // header
    const std::vector<std::string> f = SplitCsv(line);
    if (f.size() < 3) {
      return Error{file.string() + ":" + std::to_string(line_no) +
                   ": expected Subject, Trial #, Motion Description"};
    }
    try {
      cmu_[{std::stoi(f[0]), std::stoi(f[1])}] = f[2];
    } catch (const std::exception&) {
      return Error{file.string() + ":" + std::to_string(line_no) +
                   ": Subject and Trial # must be numbers"};
    }
  }
  return Status::Ok();
}

std::string TakeDescriptions::Describe(const std::filesystem::path& take_file) const {
  const std::string stem = take_file.stem().string();
  static const std::regex cmu(R"((\d+)_(\d+))");
  static const std::regex bandai(R"(dataset-\d+_([^_]+)_.+)");
  std::smatch m;
  if (std::regex_match(stem, m, cmu)) {
    const auto it = cmu_.find({std::stoi(m[1]), std::stoi(m[2])});
    if (it != cmu_.end()) return it->second;
  }
  if (std::regex_match(stem, m, bandai)) return m[1];
  return stem;
}

}  // namespace posewatch
