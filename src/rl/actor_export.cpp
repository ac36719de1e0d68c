#include "nlinkrl/rl/actor_export.hpp"

#include <cstdint>
#include <string>

#include <fmt/format.h>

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

torch::jit::Module actor_module(const ActorCritic& policy, double force_max, const ObsNormalizer* normalizer) {
  torch::NoGradGuard no_grad;
  torch::jit::Module m("NlinkrlActor");
  const auto& layers = policy.actor_layers();
  for (size_t i = 0; i < layers.size(); ++i) {
    m.register_parameter(fmt::format("w{}", i), policy.weight(layers[i]).clone().detach(), false);
    m.register_parameter(fmt::format("b{}", i), policy.bias(layers[i]).clone().detach(), false);
  }
  // The normaliser as ObsNormalizer computes it: in double from the float state, then float.
  std::string normalize;
  if (normalizer) {
    const auto d = static_cast<std::int64_t>(normalizer->mean().size());
    const auto as_tensor = [d](const std::vector<double>& v) {
      return torch::from_blob(const_cast<double*>(v.data()), {d}, torch::kFloat64).clone();
    };
    m.register_parameter("obs_mean", as_tensor(normalizer->mean()), false);
    m.register_parameter("obs_std", as_tensor(normalizer->std_dev()), false);
    static_assert(ObsNormalizer::kClip == 10.0, "the clip literal below");
    normalize = "    x = torch.clamp((x.double() - self.obs_mean) / self.obs_std, -10.0, 10.0).float()\n";
  }
  // Inside define() only torch.* functions resolve (no torch.nn.functional).
  const std::string head = policy.discrete()
      ? fmt::format("    i = torch.argmax(a, 1, True)\n"
                    "    return (i.float() * 2.0 - 1.0) * {:.17g}\n", force_max)
      : fmt::format("    return torch.clamp(a, -1.0, 1.0) * {:.17g}\n", force_max);
  // Hidden layers h = act(h w_i' + b_i), then the output a; for the classic shape exactly the
  // text it always had (the text is part of policy.pt's bytes).
  const char* act = policy.shape().activation == Activation::kRelu ? "torch.relu" : "torch.tanh";
  std::string body;
  const size_t last = layers.size() - 1;
  for (size_t i = 0; i < last; ++i)
    body += fmt::format("    h = {}(torch.matmul({}, self.w{}.t()) + self.b{})\n", act, i == 0 ? "x" : "h", i, i);
  body += fmt::format("    a = torch.matmul(h, self.w{}.t()) + self.b{}\n", last, last);
  m.define(
      "def forward(self, states):\n"
      "    x = states.float()\n" + normalize + body + head);
  m.eval();
  return m;
}

}  // namespace nlinkrl
