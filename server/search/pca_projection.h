#pragma once
// Principal-component projection of feature vectors. Windows of
// accelerations are strongly correlated (consecutive frames, coupled limbs),
// so a few components carry nearly all of their variance; a kd-tree over
// those is several times faster for the same recall than over the raw ones.

#include <cstddef>
#include <span>
#include <vector>

namespace posewatch {

struct PcaProjection {
  int input_dim = 0;
  int output_dim = 0;
  std::vector<float> mean;   // input_dim
  std::vector<float> basis;  // output_dim x input_dim, row-major, strongest component first
  double kept_variance = 0;  // fraction of the total variance the components hold

  // The OUTPUT_DIM strongest components of ROWS x DIM data (all of them when
  // OUTPUT_DIM >= DIM).
  static PcaProjection Fit(const float* data, size_t rows, size_t dim, int output_dim);
  // The identity: no projection.
  static PcaProjection Identity(int dim);

  bool identity() const { return basis.empty(); }
  // OUT gets output_dim values. Allocates nothing.
  void Apply(std::span<const float> in, std::span<float> out) const;
};

}  // namespace posewatch
