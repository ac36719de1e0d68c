#include "nlinkrl/train/normalizers.hpp"

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

Normalizers::Normalizers(const PpoConfig& config, int dim, int copies)
    : want_obs_(config.normalize_obs), want_reward_(config.normalize_reward) {
  if (want_obs_) obs_.emplace(dim);
  if (want_reward_) reward_.emplace(copies, config.gamma);
}

void Normalizers::count(const Eigen::MatrixXf& obs) {
  if (obs_) obs_->update(obs);
}

void Normalizers::normalize(Eigen::MatrixXf& obs) const {
  if (obs_) obs_->normalize(obs);
}

const double* Normalizers::learning_rewards(const double* rewards, const std::uint8_t* done,
                                            std::vector<double>& scaled) {
  if (!reward_) return rewards;
  reward_->scale(rewards, done, scaled.data());
  return scaled.data();
}

nlohmann::json Normalizers::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  if (obs_) j["obs_rms"] = obs_->to_json();
  if (reward_) j["reward"] = reward_->to_json();
  return j;
}

void Normalizers::from_json(const nlohmann::json& j) {
  // A normaliser that is not saved, or saved and not restored, must be impossible.
  const bool has_obs = j.is_object() && j.contains("obs_rms");
  const bool has_reward = j.is_object() && j.contains("reward");
  if (has_obs != want_obs_)
    throw UserError(fmt::format("resume state does not match the run's config.toml: ppo.normalize_obs is {} but the "
                                "checkpoint has {} observation statistics",
                                want_obs_, has_obs ? "its" : "no"));
  if (has_reward != want_reward_)
    throw UserError(fmt::format("resume state does not match the run's config.toml: ppo.normalize_reward is {} but "
                                "the checkpoint has {} return statistics",
                                want_reward_, has_reward ? "its" : "no"));
  if (obs_) obs_->from_json(j.at("obs_rms"));
  if (reward_) reward_->from_json(j.at("reward"));
}

}  // namespace nlinkrl
