#include "nlinkrl/rl/actor_export.hpp"

#include <fmt/format.h>

namespace nlinkrl {

torch::jit::Module actor_module(const ActorCritic& policy, double force_max) {
  torch::NoGradGuard no_grad;
  torch::jit::Module m("NlinkrlActor");
  const auto& layers = policy.actor_layers();
  for (size_t i = 0; i < layers.size(); ++i) {
    m.register_parameter(fmt::format("w{}", i), policy.weight(layers[i]).clone().detach(), false);
    m.register_parameter(fmt::format("b{}", i), policy.bias(layers[i]).clone().detach(), false);
  }
  // Inside define() only torch.* functions resolve (no torch.nn.functional).
  const std::string head = policy.discrete()
      ? fmt::format("    i = torch.argmax(a, 1, True)\n"
                    "    return (i.float() * 2.0 - 1.0) * {:.17g}\n", force_max)
      : fmt::format("    return torch.clamp(a, -1.0, 1.0) * {:.17g}\n", force_max);
  m.define(
      "def forward(self, states):\n"
      "    x = states.float()\n"
      "    h = torch.tanh(torch.matmul(x, self.w0.t()) + self.b0)\n"
      "    h = torch.tanh(torch.matmul(h, self.w1.t()) + self.b1)\n"
      "    a = torch.matmul(h, self.w2.t()) + self.b2\n" + head);
  m.eval();
  return m;
}

}  // namespace nlinkrl
