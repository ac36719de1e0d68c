#include "nlinkrl/util/activation.hpp"

#include "nlinkrl/util/fixed_dense.hpp"

namespace nlinkrl {

const char* activation_name(Activation a) { return Choice<Activation>(a).name(); }

std::optional<Activation> parse_activation(const std::string& name) {
  const auto& names = ChoiceNames<Activation>::names;
  for (std::size_t i = 0; i < names.size(); ++i)
    if (name == names[i]) return static_cast<Activation>(i);
  return std::nullopt;
}

namespace fixed {

void activate_in_place(Activation a, float* v, std::size_t size) {
  if (a == Activation::kTanh) {
    tanh_in_place(v, size);
    return;
  }
  for (std::size_t i = 0; i < size; ++i) v[i] = v[i] < 0.0f ? 0.0f : v[i];  // NaN stays NaN, as torch.relu
}

void times_derivative(Activation a, const float* h, float* d, std::size_t size) {
  if (a == Activation::kTanh) {
    for (std::size_t i = 0; i < size; ++i) d[i] *= 1.0f - h[i] * h[i];
    return;
  }
  // Set, not multiplied: 0 * inf would be NaN, and autograd's threshold_backward writes 0.
  for (std::size_t i = 0; i < size; ++i) d[i] = h[i] <= 0.0f ? 0.0f : d[i];
}

}  // namespace fixed
}  // namespace nlinkrl
