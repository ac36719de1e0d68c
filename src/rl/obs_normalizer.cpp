#include "nlinkrl/rl/obs_normalizer.hpp"

#include <algorithm>
#include <cmath>

namespace nlinkrl {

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
