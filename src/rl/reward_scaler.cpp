#include "nlinkrl/rl/reward_scaler.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

RewardScaler::RewardScaler(int copies, double gamma)
    : gamma_(gamma), ret_rms_(1), returns_(static_cast<size_t>(copies), 0.0) {}

void RewardScaler::scale(const double* rewards, const std::uint8_t* done, double* scaled) {
  const int k_n = static_cast<int>(returns_.size());
  for (int k = 0; k < k_n; ++k) returns_[k] = returns_[k] * gamma_ + rewards[k];
  ret_rms_.update(returns_.data(), k_n);  // one scalar sample per copy
  const double sd = std::sqrt(ret_rms_.var()[0] + kEpsilon);
  for (int k = 0; k < k_n; ++k) scaled[k] = std::clamp(rewards[k] / sd, -kClip, kClip);
  for (int k = 0; k < k_n; ++k)
    if (done[k]) returns_[k] = 0.0;
}

nlohmann::json RewardScaler::to_json() const { return {{"ret_rms", ret_rms_.to_json()}, {"returns", returns_}}; }

void RewardScaler::from_json(const nlohmann::json& j) {
  std::vector<double> returns;
  try {
    ret_rms_ = RunningMeanStd::from_json(j.at("ret_rms"), 1, "resume state: ret_rms");
    j.at("returns").get_to(returns);
  } catch (const nlohmann::json::exception&) {
    throw UserError("resume state: the reward scaler lacks ret_rms or returns");
  }
  if (returns.size() != returns_.size() ||
      !std::all_of(returns.begin(), returns.end(), [](double r) { return std::isfinite(r); }))
    throw UserError(fmt::format("resume state: {} finite returns expected for the reward scaler, got {}",
                                returns_.size(), returns.size()));
  returns_ = returns;
}

}  // namespace nlinkrl
