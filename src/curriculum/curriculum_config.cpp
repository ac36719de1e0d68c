#include "nlinkrl/curriculum/curriculum_config.hpp"

#include "nlinkrl/curriculum/curriculum.hpp"
#include "nlinkrl/curriculum/decay.hpp"
#include "nlinkrl/curriculum/schedule.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/parse.hpp"

namespace nlinkrl {

std::unique_ptr<CurriculumPolicy> make_curriculum(const CurriculumConfig& c, int links) {
  if (!c.enabled()) {
    if (c.adaptive) throw UserError("--cl-adaptive needs initial control values (--cl-values)");
    return nullptr;
  }
  if (c.adaptive) {
    if (!c.schedule.empty()) throw UserError("--cl-adaptive takes --cl-values, not a schedule");
    return std::make_unique<AdaptiveCurriculum>(parse_double_list(c.values, "--cl-values"),
                                                c.adaptive_params, c.damping, links);
  }
  const DecayFunction f = parse_decay_function(c.function);
  Schedule s = c.schedule.empty() ? Schedule::from_values(c.values, c.decay_steps, links)
                                  : Schedule::parse(c.schedule, links);
  return std::make_unique<Curriculum>(std::move(s), f, c.factor, c.damping);
}

}  // namespace nlinkrl
