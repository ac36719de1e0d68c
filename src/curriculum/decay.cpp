#include "nlinkrl/curriculum/decay.hpp"

#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_math.hpp"

namespace nlinkrl {

DecayFunction parse_decay_function(const std::string& name) { return Choice<DecayFunction>::parse(name, "decay function"); }

const char* to_string(DecayFunction f) { return Choice<DecayFunction>(f).name(); }

double decay_value(DecayFunction f, double tau, double factor) {
  // `!(tau < 1)` also sends NaN to 0: a broken progress must never keep the assistance on.
  if (!(tau < 1.0)) return 0.0;
  if (tau <= 0.0) return 1.0;  // before the stage starts (t < 0): the stage's own values
  switch (f) {
    case DecayFunction::linear: return 1.0 - tau;
    case DecayFunction::exponential: return fixed::pow(factor, tau);  // libm's pow varies by CPU
    case DecayFunction::quadratic: return 1.0 - tau * tau;
    case DecayFunction::sqrt: return 1.0 - std::sqrt(tau);
    case DecayFunction::discrete: return 1.0;
  }
  return 0.0;
}

void check_decay_factor(double factor) {
  if (!std::isfinite(factor) || factor <= 0.0 || factor > 1.0)
    throw UserError(fmt::format("decay factor must be in (0, 1], got {}", factor));
}

}  // namespace nlinkrl
