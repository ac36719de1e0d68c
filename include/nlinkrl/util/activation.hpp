// The hidden layers' activation (ppo.activation): tanh, the paper's and SB3's default for PPO,
// or ReLU. Both in fixed order (fixed::tanh; a ReLU is exact), so the networks keep their
// bits on every machine; the backward takes the derivative from the layer's output, as
// LibTorch's autograd does (tanh: 1 - h^2; ReLU: threshold_backward, 1 where h > 0, else 0).
#pragma once

#include <cstddef>
#include <optional>
#include <string>

#include "nlinkrl/util/choice.hpp"

namespace nlinkrl {

enum class Activation { kTanh, kRelu };
template <>
struct ChoiceNames<Activation> {
  static constexpr std::array<const char*, 2> names{"tanh", "relu"};
};

const char* activation_name(Activation a);  // "tanh", "relu": the config's and meta.json's words
std::optional<Activation> parse_activation(const std::string& name);

namespace fixed {
// v = act(v) element-wise.
void activate_in_place(Activation a, float* v, std::size_t size);
// d *= act'(z) element-wise, from h = act(z).
void times_derivative(Activation a, const float* h, float* d, std::size_t size);
}  // namespace fixed

}  // namespace nlinkrl
