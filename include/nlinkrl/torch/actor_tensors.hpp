// The actor-critic's flat parameters seen as LibTorch tensors (views, no copy), and its
// log-probabilities, entropies and values in tensors for autograd. Only the plugin and tests.
#pragma once

#include <torch/script.h>

#include "nlinkrl/io/torch_plugin.hpp"
#include "nlinkrl/rl/actor_critic.hpp"

namespace nlinkrl {

// Views into policy.params(): writing through them changes the network.
torch::Tensor params_view(ActorCritic& policy);
torch::Tensor weight_view(ActorCritic& policy, const ActorCritic::Layer& l);
torch::Tensor bias_view(ActorCritic& policy, const ActorCritic::Layer& l);

// Training path (autograd), obs [B, D], actions [B, 1] (continuous: unclipped sample;
// discrete: index 0 = -f, 1 = +f); `params` is the flat vector in `layout`'s order.
struct ActionEvaluation {
  torch::Tensor log_prob, entropy, value;  // [B] each
};
ActionEvaluation evaluate_actions(const AutogradBatch& layout, const torch::Tensor& params, const torch::Tensor& obs,
                                  const torch::Tensor& actions);
ActionEvaluation evaluate_actions(const ActorCritic& policy, const torch::Tensor& obs, const torch::Tensor& actions);

// One minibatch's loss and gradient by autograd (TorchPlugin::autograd).
void autograd_minibatch(const AutogradBatch& batch, AutogradResult& out);

}  // namespace nlinkrl
