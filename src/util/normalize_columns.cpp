#include "nlinkrl/util/normalize_columns.hpp"

#include <algorithm>

namespace nlinkrl {

void normalize_columns(const double* mean, const double* std_dev, double clip, float* x, Eigen::Index dim,
                       Eigen::Index n) {
  for (Eigen::Index k = 0; k < n; ++k) {
    float* col = x + k * dim;
    for (Eigen::Index i = 0; i < dim; ++i)
      col[i] = static_cast<float>(std::clamp((static_cast<double>(col[i]) - mean[i]) / std_dev[i], -clip, clip));
  }
}

}  // namespace nlinkrl
