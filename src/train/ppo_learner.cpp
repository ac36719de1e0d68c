#include "nlinkrl/train/ppo_learner.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include <fmt/format.h>

#include "nlinkrl/rl/ppo_schedule.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/json_integer.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {

// A training whose loss or parameters are no longer finite cannot recover: stop with the
// inputs most likely to blame, before any policy file is written from it.
void require_finite_training(double loss, const float* params, std::size_t n_params, long timesteps,
                             double learning_rate) {
  const bool params_ok = std::all_of(params, params + n_params, [](float x) { return std::isfinite(x); });
  if (std::isfinite(loss) && params_ok) return;
  throw UserError(fmt::format("training diverged at {} timesteps: the {} not finite (ppo.learning_rate = {:g}; "
                              "check it, the curriculum values and the model); no policy written",
                              timesteps, params_ok ? "loss is" : "network parameters are", learning_rate));
}

PpoLearner::PpoLearner(int obs_dim, const PpoConfig& config, bool discrete, std::uint64_t seed)
    : config_(config),
      policy_(obs_dim, NetworkShape::of(config), discrete, config.log_std_init, seed),
      ppo_(policy_, config),
      rng_shuffle_(random_stream(seed, 2)) {}

float* PpoLearner::params() { return policy_.params().data(); }
const float* PpoLearner::params() const { return policy_.params().data(); }
std::size_t PpoLearner::n_params() const { return policy_.params().size(); }

PpoLosses PpoLearner::update(const RolloutBuffer& buffer, long timesteps, long budget) {
  // The schedules follow the timesteps done, a counter of the resume state.
  const PpoLosses losses = ppo_.update(buffer, rng_shuffle_, progress_remaining(timesteps, budget));
  require_finite_training(losses.loss, params(), n_params(), timesteps, config_.learning_rate);
  return losses;
}

nlohmann::json PpoLearner::to_json() const {
  const FlatAdam& adam = ppo_.optimizer();
  const std::vector<float> p(params(), params() + n_params());
  const std::vector<float> m(adam.exp_avg().data(), adam.exp_avg().data() + adam.exp_avg().size());
  const std::vector<float> v(adam.exp_avg_sq().data(), adam.exp_avg_sq().data() + adam.exp_avg_sq().size());
  return {{"params", p}, {"adam_m", m}, {"adam_v", v}, {"adam_steps", adam.steps()},
          {"rng_shuffle", rng_state_text(rng_shuffle_)}};
}

void PpoLearner::from_json(const nlohmann::json& j) {
  std::vector<float> p, m, v;
  std::int64_t steps = 0;
  std::string rng;
  try {
    j.at("params").get_to(p);
    j.at("adam_m").get_to(m);
    j.at("adam_v").get_to(v);
    steps = json_integer_as<std::int64_t>(j.at("adam_steps"), "resume state adam_steps");
    j.at("rng_shuffle").get_to(rng);
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("resume state has a missing or mistyped learner field: {}", e.what()));
  }
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw UserError("resume state: " + what);
  };
  auto finite = [](const std::vector<float>& x) {
    return std::all_of(x.begin(), x.end(), [](float a) { return std::isfinite(a); });
  };
  require(!p.empty() && finite(p), "params are empty or not finite");
  require(p.size() == n_params(), fmt::format("does not match the run's config.toml: {} parameters, the network has {}",
                                              p.size(), n_params()));
  require(m.size() == p.size() && v.size() == p.size(), "the optimiser's moments do not match the parameters in size");
  require(finite(m) && finite(v) && std::all_of(v.begin(), v.end(), [](float x) { return x >= 0; }),
          "the optimiser's moments are not finite (or a second moment is negative)");
  require(steps >= 0, "adam_steps is negative");
  restore_rng_state(rng_shuffle_, rng);
  std::memcpy(params(), p.data(), p.size() * sizeof(float));
  auto& adam = ppo_.optimizer();
  adam.exp_avg() = Eigen::Map<const Eigen::VectorXf>(m.data(), static_cast<Eigen::Index>(m.size()));
  adam.exp_avg_sq() = Eigen::Map<const Eigen::VectorXf>(v.data(), static_cast<Eigen::Index>(v.size()));
  adam.steps() = steps;
}

}  // namespace nlinkrl
