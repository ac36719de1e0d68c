// The trained actor as a policy file's TorchScript module (io/policy_file.hpp saves it):
// forward(states[B, 2N+2]) -> force[B, 1] in newtons. Next to the actor, so that a change of
// the network changes its export in the same layer.
#pragma once

#include <torch/script.h>

#include "nlinkrl/rl/actor_critic.hpp"

namespace nlinkrl {

// TorchScript module of the deterministic actor (mean clipped to [-1, 1] times f_cart, or
// argmax of the two logits for the discrete scheme).
torch::jit::Module actor_module(const ActorCritic& policy, double force_max);

}  // namespace nlinkrl
