// The trained actor as what a policy file's TorchScript module computes (io/policy_file.hpp
// saves it; the LibTorch plugin builds the module): forward(states[B, 2N+2]) -> force[B, 1]
// in newtons. Next to the actor, so that a change of the network changes its export in the
// same layer.
#pragma once

#include <nlohmann/json.hpp>

#include "nlinkrl/io/policy_module.hpp"
#include "nlinkrl/rl/actor_critic.hpp"
#include "nlinkrl/rl/obs_normalizer.hpp"

namespace nlinkrl {

// The module of the deterministic actor (mean clipped to [-1, 1] times f_cart, or
// argmax of the two logits for the discrete scheme). With a normaliser its frozen statistics
// are folded in (float64 parameters obs_mean, obs_std = sqrt(var + eps)): the module still
// maps raw states to newtons.
PolicyModuleSpec actor_module(const ActorCritic& policy, double force_max, const ObsNormalizer* normalizer = nullptr);
// meta.json's record of a folded normaliser (its epsilon and clip), read by the fast forward.
void record_obs_normalization(nlohmann::json& meta);
// meta.json's "network" (activation, layers and widths), read by the fast forward; nothing
// for the classic shape (2 x width tanh, actor and critic), whose files never had it.
void record_network(nlohmann::json& meta, const NetworkShape& shape);

}  // namespace nlinkrl
