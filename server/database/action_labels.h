#pragma once
// Action labels of database takes, from their descriptions. All rules live
// in one table (action_labels.cc), so adding a word or a label is one line.

#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "common/util/result.h"

namespace posewatch {

// Every label the rules can give, "other" last.
const std::vector<std::string>& ActionLabels();

// The label whose keyword appears earliest in DESCRIPTION ("playground -
// climb, jump down" is climbing); "other" when none does.
std::string LabelFromDescription(std::string_view description);

// Descriptions of takes, from what the collections ship:
// - cmu_descriptions.csv (Subject, Trial #, Motion Description, ...) beside
//   or above the take: files named SSS_TT.bvh;
// - Bandai names: dataset-N_{content}_{style}_{id}.bvh -> content;
// - otherwise the file name itself (e.g. "old_walk_03").
class TakeDescriptions {
 public:
  // Reads every *_descriptions.csv under the folders.
  static Result<TakeDescriptions> Load(const std::vector<std::filesystem::path>& folders);

  std::string Describe(const std::filesystem::path& take_file) const;
  const std::vector<std::filesystem::path>& files() const { return files_; }

 private:
  Status ReadCsv(const std::filesystem::path& file);

  std::map<std::pair<int, int>, std::string> cmu_;  // (subject, trial) -> description
  std::vector<std::filesystem::path> files_;
};

}  // namespace posewatch
