#pragma once
// k-nearest-neighbour search over feature vectors with FLANN: a forest of
// randomised kd-trees (approximate, fast) or a single kd-tree searched
// exactly. The index refers to the caller's feature matrix; it must outlive
// the index.

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/util/result.h"

namespace posewatch {

struct IndexParams {
  // Single kd-tree, exact search: the same neighbours from every build.
  // Debian's FLANN seeds its randomised forest from std::random_device, so
  // each build of one would search differently (docs/benchmarks.md).
  bool exact = true;
  int trees = 1;     // not exact: randomised kd-trees (one with more checks measures best)
  int checks = 256;  // not exact: leaves visited per query (accuracy / speed)

  std::string Describe() const;
};

class FeatureIndex {
 public:
  FeatureIndex();
  ~FeatureIndex();
  FeatureIndex(FeatureIndex&&) noexcept;
  FeatureIndex& operator=(FeatureIndex&&) noexcept;

  // DATA: ROWS x DIM floats, row-major, kept alive by the caller.
  Status Build(const float* data, size_t rows, size_t dim, const IndexParams& params);

  // FLANN's own serialisation of the trees (without the data). Deserialize
  // checks the header's sizes, but BYTES must be otherwise intact (the
  // database cache checks its checksum first): FLANN's loader aborts the
  // process on malformed input.
  Result<std::string> Serialize() const;
  Status Deserialize(std::string_view bytes, const float* data, size_t rows, size_t dim,
                     const IndexParams& params);

  // Fills INDICES and SQUARED_DISTANCES (same length K) nearest first;
  // returns how many were found (< K only when the index has fewer rows).
  int Search(std::span<const float> query, std::span<int> indices,
             std::span<float> squared_distances) const;

  size_t MemoryBytes() const;  // the trees, not the feature matrix
  size_t rows() const { return rows_; }
  size_t dim() const { return dim_; }
  bool built() const { return impl_ != nullptr; }
  const IndexParams& params() const { return params_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  size_t rows_ = 0;
  size_t dim_ = 0;
  IndexParams params_;
};

// The K nearest rows of DATA (ROWS x DIM) to QUERY by brute force, nearest
// first: the reference the index is measured against.
std::vector<int> ExactNeighbours(const float* data, size_t rows, size_t dim,
                                 std::span<const float> query, int k);

}  // namespace posewatch
