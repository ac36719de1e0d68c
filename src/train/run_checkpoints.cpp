#include "nlinkrl/train/run_checkpoints.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

void RunCheckpoints::save(const RunCounters& counters, const std::vector<TrainingComponent*>& components,
                          const PolicyModuleSpec& policy, const nlohmann::json& meta) {
  ResumeState s;
  s.counters = counters;
  for (const TrainingComponent* c : components) s.components[c->name()] = c->to_json();
  manager_.save(s, policy, meta);
}

std::optional<RunCounters> RunCheckpoints::restore(const std::vector<TrainingComponent*>& components) const {
  const auto saved = manager_.latest([&](const ResumeState& s) { load(s, components); });
  if (!saved) return std::nullopt;
  return saved->counters;
}

void RunCheckpoints::load(const ResumeState& s, const std::vector<TrainingComponent*>& components) const {
  auto mismatch = [](const std::string& what) {
    return UserError("resume state does not match the run's config.toml: " + what);
  };
  if (s.counters.timesteps != s.counters.rollouts * steps_per_rollout_)
    throw mismatch(fmt::format("{} timesteps after {} rollouts of {} steps", s.counters.timesteps, s.counters.rollouts,
                               steps_per_rollout_));
  for (const auto& entry : s.components) {
    const std::string& name = entry.first;
    if (std::none_of(components.begin(), components.end(), [&](const TrainingComponent* c) { return name == c->name(); }))
      throw mismatch(fmt::format("it has {} state, which the config does not use", name));
  }
  for (TrainingComponent* c : components) {
    if (!s.has(c->name())) throw UserError(fmt::format("resume state: no {} (the run's config uses it)", c->name()));
    c->from_json(s.at(c->name()));
  }
}

}  // namespace nlinkrl
