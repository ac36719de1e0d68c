// The training's normalisers, as SB3's VecNormalize: ppo.normalize_obs (the observations'
// running statistics) and ppo.normalize_reward (the returns' scale). Either may be off; the
// resume state holds the ones that are on, and a checkpoint with a different set is refused.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "nlinkrl/rl/obs_normalizer.hpp"
#include "nlinkrl/rl/ppo_config.hpp"
#include "nlinkrl/rl/reward_scaler.hpp"
#include "nlinkrl/train/training_component.hpp"

namespace nlinkrl {

class Normalizers : public TrainingComponent {
 public:
  Normalizers(const PpoConfig& config, int dim, int copies);

  bool any() const { return obs_ || reward_; }
  const ObsNormalizer* obs() const { return obs_ ? &*obs_ : nullptr; }
  bool scales_rewards() const { return reward_.has_value(); }

  // Counts observations (D x B columns; every one a step or reset returns, before it is normalised).
  void count(const Eigen::MatrixXf& obs);
  // In place, with the statistics as they are.
  void normalize(Eigen::MatrixXf& obs) const;
  // The rewards PPO learns from: `rewards` scaled into `scaled` (then returned), or `rewards` itself.
  const double* learning_rewards(const double* rewards, const std::uint8_t* done, std::vector<double>& scaled);

  const char* name() const override { return "normalizer"; }
  nlohmann::json to_json() const override;  // {"obs_rms": .., "reward": ..}, the ones that are on
  void from_json(const nlohmann::json& j) override;

 private:
  bool want_obs_, want_reward_;
  std::optional<ObsNormalizer> obs_;    // SB3 VecNormalize's obs_rms
  std::optional<RewardScaler> reward_;  // its ret_rms and returns
};

}  // namespace nlinkrl
