#include "server/reconstruction/lazy_neighborhood_graph.h"

#include <algorithm>
#include <limits>

namespace posewatch {

LazyNeighborhoodGraph::LazyNeighborhoodGraph(int columns, int k, int max_step)
    : columns_(std::max(columns, 1)),
      k_(std::max(k, 1)),
      max_step_(max_step),
      nodes_(static_cast<size_t>(columns_) * k_),
      counts_(columns_, 0),
      worst_(columns_, 0.0f) {}

void LazyNeighborhoodGraph::Update(std::span<const int> frames, std::span<const int> takes,
                                   std::span<const float> distances) {
  newest_ = (newest_ + 1) % columns_;
  filled_ = std::min(filled_ + 1, columns_);
  const int n = static_cast<int>(std::min<size_t>(frames.size(), k_));
  GraphNode* column = &nodes_[static_cast<size_t>(newest_) * k_];
  counts_[newest_] = n;
  float worst = 0;
  for (int i = 0; i < n; ++i) {
    column[i].take = takes[i];
    column[i].distance = distances[i];
    column[i].frame = frames[i];
    worst = std::max(worst, distances[i]);
  }
  worst_[newest_] = worst;

  // Shortest paths through the window, oldest column first. M x K x K tests.
  const int oldest = (newest_ - filled_ + 1 + columns_) % columns_;
  float skipped = 0;  // worst distances of the columns before the current one
  for (int step = 0; step < filled_; ++step) {
    const int c = (oldest + step) % columns_;
    GraphNode* col = &nodes_[static_cast<size_t>(c) * k_];
    const GraphNode* before =
        step > 0 ? &nodes_[static_cast<size_t>((c - 1 + columns_) % columns_) * k_] : nullptr;
    const int before_count = step > 0 ? counts_[(c - 1 + columns_) % columns_] : 0;
    for (int i = 0; i < counts_[c]; ++i) {
      GraphNode& node = col[i];
      node.path_cost = node.distance + skipped;
      node.path_length = 1;
      for (int j = 0; j < before_count; ++j) {
        const GraphNode& p = before[j];
        const int gap = node.frame - p.frame;
        if (p.take != node.take || gap < 1 || gap > max_step_) continue;
        const float cost = p.path_cost + node.distance;
        if (node.path_length == 1 || cost < node.path_cost) {
          node.path_cost = cost;
          node.path_length = p.path_length + 1;
        }
      }
    }
    skipped += worst_[c];
  }
}

std::span<const GraphNode> LazyNeighborhoodGraph::Newest() const {
  if (newest_ < 0) return {};
  return {&nodes_[static_cast<size_t>(newest_) * k_], static_cast<size_t>(counts_[newest_])};
}

void PathWeights(std::span<const float> costs, std::span<float> weights) {
  if (costs.empty()) return;
  const float max_cost = *std::max_element(costs.begin(), costs.end());
  float sum = 0;
  for (float c : costs) sum += max_cost - c;
  for (size_t i = 0; i < costs.size(); ++i) {
    weights[i] = sum > std::numeric_limits<float>::epsilon() ? (max_cost - costs[i]) / sum
                                                             : 1.0f / costs.size();
  }
}

}  // namespace posewatch
