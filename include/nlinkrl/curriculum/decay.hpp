// Decay functions of the curriculum (paper 2.5, Fig. 3; DESIGN "Curriculum").
// g(tau) maps the progress tau through one schedule stage to the weight of that stage's own
// control values: g = 1 at tau = 0 and g = 0 at tau >= 1 ("the rest drops to the next value
// at tau = 1"), so value = next + (current - next) * g(tau).
#pragma once

#include <string>

#include "nlinkrl/util/choice.hpp"

namespace nlinkrl {

enum class DecayFunction { linear, exponential, quadratic, sqrt, discrete };
template <>
struct ChoiceNames<DecayFunction> {
  static constexpr std::array<const char*, 5> names{"linear", "exponential", "quadratic", "sqrt", "discrete"};
};

// The paper's choice (4.2, 4.3): exponential decay with factor f = 0.005.
constexpr DecayFunction kDefaultDecayFunction = DecayFunction::exponential;
constexpr double kDefaultDecayFactor = 0.005;

// "linear|exponential|quadratic|sqrt|discrete" (exact spelling); UserError on anything else.
DecayFunction parse_decay_function(const std::string& name);
const char* to_string(DecayFunction f);

// Weight g(tau) of the current stage at progress tau (clamped below at 0):
//   linear 1 - tau, quadratic 1 - tau^2, sqrt 1 - sqrt(tau), exponential f^tau,
//   discrete 1; and 0 for every function at tau >= 1.
// `factor` is only used by exponential. No validation here (called once per env step).
double decay_value(DecayFunction f, double tau, double factor = kDefaultDecayFactor);

// UserError unless 0 < factor <= 1 and finite (f = 1 makes exponential equal discrete).
void check_decay_factor(double factor);

}  // namespace nlinkrl
