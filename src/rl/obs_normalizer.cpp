#include "nlinkrl/rl/obs_normalizer.hpp"

#include <algorithm>
#include <cmath>

namespace nlinkrl {

void normalize_columns(const double* mean, const double* std_dev, double clip, float* x, Eigen::Index dim,
                       Eigen::Index n) {
  for (Eigen::Index k = 0; k < n; ++k) {
    float* col = x + k * dim;
    for (Eigen::Index i = 0; i < dim; ++i)
      col[i] = static_cast<float>(std::clamp((static_cast<double>(col[i]) - mean[i]) / std_dev[i], -clip, clip));
  }
}

ObsNormalizer::ObsNormalizer(int dim) : rms_(dim) { refresh(); }

void ObsNormalizer::update(const Eigen::MatrixXf& obs) {
  rms_.update(obs.data(), static_cast<int>(obs.cols()));
  refresh();
}

void ObsNormalizer::normalize(Eigen::MatrixXf& obs) const { normalize(obs.data(), obs.cols()); }

void ObsNormalizer::normalize(float* cols, Eigen::Index n) const {
  normalize_columns(rms_.mean().data(), std_.data(), kClip, cols, rms_.dim(), n);
}

void ObsNormalizer::from_json(const nlohmann::json& j) {
  rms_ = RunningMeanStd::from_json(j, rms_.dim(), "resume state: obs_rms");
  refresh();
}

void ObsNormalizer::refresh() {
  std_.resize(rms_.var().size());
  for (size_t i = 0; i < std_.size(); ++i) std_[i] = std::sqrt(rms_.var()[i] + kEpsilon);
}

}  // namespace nlinkrl
