#pragma once
// The Online Lazy Neighborhood Graph (Tautges et al. 2011; thesis 4.2): the K
// nearest database nodes of each of the last M sensor windows, as an M x K
// array. Two nodes in adjacent columns are joined when the second follows the
// first in the database (same take, at most MAX_STEP frames on). Each update
// adds a column, drops the oldest and finds, for every newest node, the
// cheapest path ending there (the sum of the feature distances along it).
// A node without a predecessor starts a path that pays the worst distance of
// each column it skipped, so coherent paths win over isolated matches.
// Preallocated; an update allocates nothing.

#include <span>
#include <vector>

namespace posewatch {

struct GraphNode {
  int frame = -1;  // database frame
  int take = -1;
  float distance = 0;   // feature distance of the node's own match
  float path_cost = 0;  // cheapest path ending at this node
  int path_length = 0;  // columns the path really spans (1 = no predecessor)
};

class LazyNeighborhoodGraph {
 public:
  LazyNeighborhoodGraph(int columns, int k, int max_step);

  // FRAMES, TAKES and DISTANCES of the new column's nodes (up to K).
  void Update(std::span<const int> frames, std::span<const int> takes,
              std::span<const float> distances);

  // The newest column, with path costs.
  std::span<const GraphNode> Newest() const;
  int columns() const { return columns_; }

 private:
  int columns_, k_, max_step_;
  int filled_ = 0;  // columns holding nodes
  int newest_ = -1;
  std::vector<GraphNode> nodes_;  // ring of columns x k
  std::vector<int> counts_;       // nodes per column
  std::vector<float> worst_;      // worst distance per column
};

// Eq. (1): w_i = (max C - C_i) / sum_j (max C - C_j); equal weights when all
// costs are equal. WEIGHTS gets one value per cost.
void PathWeights(std::span<const float> costs, std::span<float> weights);

}  // namespace posewatch
