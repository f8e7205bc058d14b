#include "server/search/pca_projection.h"

#include <algorithm>

#include <Eigen/Dense>

namespace posewatch {

PcaProjection PcaProjection::Identity(int dim) {
  PcaProjection p;
  p.input_dim = p.output_dim = dim;
  p.kept_variance = 1.0;
  return p;
}

PcaProjection PcaProjection::Fit(const float* data, size_t rows, size_t dim, int output_dim) {
  if (output_dim <= 0 || static_cast<size_t>(output_dim) >= dim || rows < 2) {
    return Identity(static_cast<int>(dim));
  }
  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> x(
      data, static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(dim));
  const Eigen::VectorXd mean = x.cast<double>().colwise().mean();
  const Matrix centred = x.cast<double>().rowwise() - mean.transpose();
  const Matrix covariance = centred.transpose() * centred / static_cast<double>(rows - 1);
  Eigen::SelfAdjointEigenSolver<Matrix> solver(covariance);
  // Eigen sorts eigenvalues in increasing order.
  const Eigen::VectorXd values = solver.eigenvalues().cwiseMax(0.0);
  PcaProjection p;
  p.input_dim = static_cast<int>(dim);
  p.output_dim = output_dim;
  p.mean.assign(dim, 0.0f);
  for (size_t c = 0; c < dim; ++c) p.mean[c] = static_cast<float>(mean[c]);
  p.basis.resize(static_cast<size_t>(output_dim) * dim);
  double kept = 0;
  for (int k = 0; k < output_dim; ++k) {
    const Eigen::Index col = static_cast<Eigen::Index>(dim) - 1 - k;
    kept += values[col];
    for (size_t c = 0; c < dim; ++c) {
      p.basis[k * dim + c] =
          static_cast<float>(solver.eigenvectors()(static_cast<Eigen::Index>(c), col));
    }
  }
  p.kept_variance = values.sum() > 0 ? kept / values.sum() : 1.0;
  return p;
}

void PcaProjection::Apply(std::span<const float> in, std::span<float> out) const {
  if (identity()) {
    std::copy(in.begin(), in.begin() + input_dim, out.begin());
    return;
  }
  for (int k = 0; k < output_dim; ++k) {
    const float* b = basis.data() + static_cast<size_t>(k) * input_dim;
    float s = 0;
    for (int c = 0; c < input_dim; ++c) s += b[c] * (in[c] - mean[c]);
    out[k] = s;
  }
}

}  // namespace posewatch
