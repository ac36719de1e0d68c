#include "nlinkrl/curriculum/curriculum_policy.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlinkrl/curriculum/adaptive_curriculum.hpp"
#include "nlinkrl/curriculum/curriculum.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

void CurriculumPolicy::apply(long t, PendulumBatch& envs, SpringDampers& scratch) const {
  coefficients(t, scratch);
  envs.set_spring_dampers(scratch);
}

std::unique_ptr<CurriculumPolicy> make_curriculum(const nlohmann::json& j) {
  const auto type = j.is_object() ? j.find("type") : j.end();
  if (type == j.end() || !type->is_string())
    throw UserError("curriculum state: no \"type\" (expected \"schedule\" or \"adaptive\")");
  const std::string t = type->get<std::string>();
  if (t == "schedule") return std::make_unique<Curriculum>(Curriculum::from_json_config(j));
  if (t == "adaptive")
    return std::make_unique<AdaptiveCurriculum>(AdaptiveCurriculum::from_json_config(j));
  throw UserError(fmt::format(
      "curriculum state: type '{}' is not one of schedule|adaptive", t));
}

}  // namespace nlinkrl
