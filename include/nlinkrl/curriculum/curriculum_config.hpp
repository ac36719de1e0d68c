// The curriculum of a training ([curriculum] in a config file), with defaults, and the one
// function that builds it.
#pragma once

#include <memory>
#include <string>

#include "nlinkrl/curriculum/adaptive_curriculum.hpp"
#include "nlinkrl/curriculum/curriculum.hpp"
#include "nlinkrl/curriculum/decay.hpp"
#include "nlinkrl/curriculum/curriculum_policy.hpp"

namespace nlinkrl {

struct CurriculumConfig {
  std::string values;             // "1,0.8": one vector decaying to zero at decay_steps
  std::string schedule;           // "1,8@5000;0.5,4@9000": several stages
  long decay_steps = 0;
  std::string function = to_string(kDefaultDecayFunction);  // the paper's: exponential
  double factor = kDefaultDecayFactor;    // decay factor of the exponential function
  double damping = kDefaultDampingRatio;  // zeta [s]: d_j = zeta * k_j
  bool adaptive = false;          // withdraw assistance on performance (docs/curriculum.md)
  AdaptiveParams adaptive_params; // the adaptive rule's min_step, max_step, floor
  bool enabled() const { return !values.empty() || !schedule.empty(); }
};

// Builds the configured curriculum (nullptr when none); UserError on a bad one.
std::unique_ptr<CurriculumPolicy> make_curriculum(const CurriculumConfig& c, int links);

}  // namespace nlinkrl
