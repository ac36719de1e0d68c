#include "nlinkrl/rl/actor_export.hpp"

#include <cstdint>
#include <vector>

namespace nlinkrl {

void record_obs_normalization(nlohmann::json& meta) {
  meta["obs_normalization"] = {{"epsilon", ObsNormalizer::kEpsilon}, {"clip", ObsNormalizer::kClip}};
}

void record_network(nlohmann::json& meta, const NetworkShape& shape) {
  if (shape.classic()) return;  // files of the classic shape stay byte for byte as before
  meta["network"] = {{"activation", activation_name(shape.activation)},
                     {"actor_layers", shape.actor_layers},
                     {"actor_hidden", shape.actor_hidden},
                     {"critic_layers", shape.critic_layers},
                     {"critic_hidden", shape.critic_hidden}};
}

PolicyModuleSpec actor_module(const ActorCritic& policy, double force_max, const ObsNormalizer* normalizer) {
  PolicyModuleSpec m;
  m.kind = PolicyModuleSpec::Kind::kActor;
  m.force_max = force_max;
  m.activation = policy.shape().activation;
  m.discrete = policy.discrete();
  const float* p = policy.params().data();
  for (const auto& l : policy.actor_layers()) {
    const std::int64_t n = l.rows * l.cols;
    m.layers.push_back({l.rows, l.cols, std::vector<float>(p + l.offset, p + l.offset + n),
                        std::vector<float>(p + l.offset + n, p + l.offset + n + l.rows)});
  }
  if (normalizer) {
    m.obs_mean = normalizer->mean();
    m.obs_std = normalizer->std_dev();
  }
  return m;
}

}  // namespace nlinkrl
