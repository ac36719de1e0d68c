// Reward scaling as Stable-Baselines3's VecNormalize(norm_reward=True): per copy the
// discounted return ret = ret * gamma + r, its running variance over all copies and steps,
// and the reward the learner sees r / sqrt(var + 1e-8) clipped to +-10; ret restarts at 0
// when the copy's episode ends. Only what PPO learns from is scaled: the rollout mean reward
// of the evaluation trigger (lambda_r) and progress.csv stay the environment's.
#pragma once

#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlinkrl/rl/running_mean_std.hpp"

namespace nlinkrl {

class RewardScaler : public VecNormalizeDefaults {
 public:
  RewardScaler(int copies, double gamma);

  // One step of all copies: updates the statistics with the new returns, writes the scaled
  // rewards, then restarts the returns of copies whose episode ended (done[k] = 1).
  void scale(const double* rewards, const std::uint8_t* done, double* scaled);

  const RunningMeanStd& ret_rms() const { return ret_rms_; }
  const std::vector<double>& returns() const { return returns_; }

  nlohmann::json to_json() const;  // {"ret_rms": {...}, "returns": [...]}
  void from_json(const nlohmann::json& j);  // UserError on a bad or mis-sized state

 private:
  double gamma_;
  RunningMeanStd ret_rms_;
  std::vector<double> returns_;
};

}  // namespace nlinkrl
