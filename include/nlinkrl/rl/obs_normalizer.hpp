// Observation normalisation as Stable-Baselines3's VecNormalize(norm_obs=True):
// clip((obs - mean) / sqrt(var + 1e-8), -10, 10) with the running statistics of every
// observation the training collected. Only the trainer updates them; evaluation and the
// exported policy use them frozen. The observation is the state rounded to float (as the
// network's input always is); the formula runs in double and rounds to float once, so the
// trainer, the fast forward and the TorchScript module give the same bits.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "nlinkrl/rl/running_mean_std.hpp"
#include "nlinkrl/util/normalize_columns.hpp"

namespace nlinkrl {

class ObsNormalizer : public VecNormalizeDefaults {
 public:
  explicit ObsNormalizer(int dim);

  // Counts a batch of observations (D x B columns): training only.
  void update(const Eigen::MatrixXf& obs);
  // In place, with the statistics as they are (frozen).
  void normalize(Eigen::MatrixXf& obs) const;
  void normalize(float* cols, Eigen::Index n) const;

  const RunningMeanStd& rms() const { return rms_; }
  const std::vector<double>& mean() const { return rms_.mean(); }
  const std::vector<double>& std_dev() const { return std_; }  // sqrt(var + epsilon)

  nlohmann::json to_json() const { return rms_.to_json(); }
  void from_json(const nlohmann::json& j);  // UserError on a bad or mis-sized state

 private:
  void refresh();
  RunningMeanStd rms_;
  std::vector<double> std_;
};

}  // namespace nlinkrl
