#include "server/search/feature_index.h"

#include <cmath>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include <flann/flann.hpp>

namespace posewatch {

struct FeatureIndex::Impl {
  using Distance = flann::L2<float>;
  Impl(const float* data, size_t rows, size_t dim, const IndexParams& p)
      : matrix(const_cast<float*>(data), rows, dim),
        search(p.exact ? flann::FLANN_CHECKS_UNLIMITED : p.checks) {
    if (p.exact) {
      index = std::make_unique<flann::KDTreeSingleIndex<Distance>>(
          matrix, flann::KDTreeSingleIndexParams(10));
    } else {
      index =
          std::make_unique<flann::KDTreeIndex<Distance>>(matrix, flann::KDTreeIndexParams(p.trees));
    }
    search.cores = 1;  // one query per call; the server runs sessions in parallel
  }
  flann::Matrix<float> matrix;
  std::unique_ptr<flann::NNIndex<Distance>> index;
  flann::SearchParams search;
};

namespace {

// The K nearest straight into the caller's arrays, nearest first: FLANN's
// knnSearch allocates a result set and an index matrix per query.
class SpanResultSet final : public flann::ResultSet<float> {
 public:
  SpanResultSet(std::span<int> indices, std::span<float> distances, size_t k)
      : indices_(indices), distances_(distances), k_(k) {}
  bool full() const override { return count_ == k_; }
  float worstDist() const override { return worst_; }
  void addPoint(float dist, size_t index) override {
    if (dist >= worst_) return;
    if (count_ < k_) ++count_;
    size_t i = count_ - 1;
    for (; i > 0 && distances_[i - 1] > dist; --i) {
      distances_[i] = distances_[i - 1];
      indices_[i] = indices_[i - 1];
    }
    distances_[i] = dist;
    indices_[i] = static_cast<int>(index);
    if (count_ == k_) worst_ = distances_[k_ - 1];
  }
  size_t count() const { return count_; }

 private:
  std::span<int> indices_;
  std::span<float> distances_;
  size_t k_, count_ = 0;
  float worst_ = std::numeric_limits<float>::max();
};

}  // namespace

FeatureIndex::FeatureIndex() = default;
FeatureIndex::~FeatureIndex() = default;
FeatureIndex::FeatureIndex(FeatureIndex&&) noexcept = default;
FeatureIndex& FeatureIndex::operator=(FeatureIndex&&) noexcept = default;

std::string IndexParams::Describe() const {
  if (exact) return "FLANN single kd-tree, exact search";
  return "FLANN randomised kd-tree forest, " + std::to_string(trees) + " trees, " +
         std::to_string(checks) + " checks";
}

Status FeatureIndex::Build(const float* data, size_t rows, size_t dim, const IndexParams& params) {
  if (rows == 0 || dim == 0) return Error{"cannot index an empty feature matrix"};
  try {
    auto impl = std::make_unique<Impl>(data, rows, dim, params);
    impl->index->buildIndex();
    impl_ = std::move(impl);
  } catch (const std::exception& e) {
    return Error{std::string("FLANN index build failed: ") + e.what()};
  }
  rows_ = rows;
  dim_ = dim;
  params_ = params;
  return Status::Ok();
}

Result<std::string> FeatureIndex::Serialize() const {
  if (!impl_) return Error{"index not built"};

  char* buffer = nullptr;
  size_t size = 0;
  FILE* f = open_memstream(&buffer, &size);
  if (f == nullptr) return Error{"open_memstream failed"};
  try {
    impl_->index->saveIndex(f);
  } catch (const std::exception& e) {
    std::fclose(f);
    std::free(buffer);
    return Error{std::string("FLANN index save failed: ") + e.what()};
  }
  std::fclose(f);
  std::string out(buffer, size);
  std::free(buffer);
  return out;
}

Status FeatureIndex::Deserialize(std::string_view bytes, const float* data, size_t rows, size_t dim,
                                 const IndexParams& params) {
  if (bytes.empty()) return Error{"empty index"};
  FILE* f = fmemopen(const_cast<char*>(bytes.data()), bytes.size(), "rb");
  if (f == nullptr) return Error{"fmemopen failed"};
  try {
    // FLANN terminates the process (a throw from a destructor) when it loads
    // an index for other data, so its header is checked first.
    const flann::IndexHeader header = flann::load_header(f);
    const bool exact = header.h.index_type == flann::FLANN_INDEX_KDTREE_SINGLE;
    if (header.h.rows != rows || header.h.cols != dim || exact != params.exact ||
        header.h.data_type != flann::FLANN_FLOAT32) {
      std::fclose(f);
      return Error{"saved index is for " + std::to_string(header.h.rows) + "x" +
                   std::to_string(header.h.cols) + " features, not " + std::to_string(rows) + "x" +
                   std::to_string(dim)};
    }
    std::rewind(f);
    auto impl = std::make_unique<Impl>(data, rows, dim, params);
    impl->index->loadIndex(f);
    std::fclose(f);
    impl_ = std::move(impl);
  } catch (const std::exception& e) {
    std::fclose(f);
    return Error{std::string("saved index is unreadable: ") + e.what()};
  }
  rows_ = rows;
  dim_ = dim;
  params_ = params;
  return Status::Ok();
}

size_t FeatureIndex::MemoryBytes() const {
  return impl_ ? impl_->index->usedMemory() : 0;
}

int FeatureIndex::Search(std::span<const float> query, std::span<int> indices,
                         std::span<float> squared_distances) const {
  const size_t k = std::min({indices.size(), squared_distances.size(), rows_});
  if (!impl_ || k == 0 || query.size() != dim_) return 0;
  // A query FLANN cannot order (inf or NaN) finds nothing instead of rows it never wrote.
  for (float v : query) {
    if (!std::isfinite(v)) return 0;
  }
  std::fill(indices.begin(), indices.begin() + k, -1);
  std::fill(squared_distances.begin(), squared_distances.begin() + k,
            std::numeric_limits<float>::infinity());
  SpanResultSet result(indices, squared_distances, k);
  impl_->index->findNeighbors(result, query.data(), impl_->search);
  return static_cast<int>(result.count());
}

std::vector<int> ExactNeighbours(const float* data, size_t rows, size_t dim,
                                 std::span<const float> query, int k) {
  std::vector<std::pair<float, int>> d(rows);
  for (size_t r = 0; r < rows; ++r) {
    float s = 0;
    for (size_t c = 0; c < dim; ++c)
      s += (data[r * dim + c] - query[c]) * (data[r * dim + c] - query[c]);
    d[r] = {s, static_cast<int>(r)};
  }
  const size_t n = std::min(rows, static_cast<size_t>(std::max(k, 0)));
  std::partial_sort(d.begin(), d.begin() + n, d.end());
  std::vector<int> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = d[i].second;
  return out;
}

}  // namespace posewatch
