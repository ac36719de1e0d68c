#include "nlinkrl/curriculum/curriculum.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/json_integer.hpp"

namespace nlinkrl {

void check_damping_ratio(double zeta) {
  if (!std::isfinite(zeta) || zeta < 0)
    throw UserError(fmt::format("damping ratio zeta must be finite and >= 0 s, got {}", zeta));
}

Curriculum::Curriculum(Schedule schedule, DecayFunction function, double factor, double zeta)
    : schedule_(std::move(schedule)), function_(function), factor_(factor), zeta_(zeta) {
  check_decay_factor(factor);
  check_damping_ratio(zeta);
  const size_t P = static_cast<size_t>(schedule_.parts());
  const long rows = std::max(schedule_.end_step(), 0L);
  if (static_cast<size_t>(rows) <= kMaxTableValues / (2 * P)) {
    std::vector<double> values(static_cast<size_t>(rows) * 2 * P);
    for (long t = 0; t < rows; ++t) {
      double* row = values.data() + static_cast<size_t>(t) * 2 * P;
      compute(t, row, row + P);
    }
    table_ = SpringDamperTable(schedule_.parts(), std::move(values));
  }
}

double Curriculum::weight(long t, size_t& stage) const {
  stage = schedule_.stage_at(t);
  if (stage == schedule_.stages().size()) return -1.0;
  const long begin = schedule_.stage_begin(stage);
  const long end = schedule_.stages()[stage].decay_step;
  // t < begin only happens for t < 0 in stage 0: tau < 0 gives g = 1 (the initial values).
  const double tau = static_cast<double>(t - begin) / static_cast<double>(end - begin);
  return decay_value(function_, tau, factor_);
}

void Curriculum::control_values(long t, double* out) const {
  const int P = schedule_.parts();
  size_t i = 0;
  const double g = weight(t, i);
  if (g < 0) {
    std::fill(out, out + P, 0.0);  // past the last decay step: exactly the unassisted system
    return;
  }
  const auto& stages = schedule_.stages();
  const double* current = stages[i].values.data();
  if (i + 1 == stages.size()) {
    for (int j = 0; j < P; ++j) out[j] = g * current[j];  // the last stage decays to zero
  } else {
    const double* next = stages[i + 1].values.data();
    for (int j = 0; j < P; ++j) out[j] = g * current[j] + (1.0 - g) * next[j];
  }
}

void Curriculum::compute(long t, double* k, double* d) const {
  control_values(t, k);
  for (int j = 0; j < schedule_.parts(); ++j) d[j] = zeta_ * k[j];
}

void Curriculum::coefficients(long t, SpringDampers& out) const {
  const size_t P = static_cast<size_t>(schedule_.parts());
  out.stiffness.resize(P);  // no allocation once out has held P values
  out.damping.resize(P);
  if (in_table(t)) {
    const double* k = table_.stiffness(t);
    const double* d = table_.damping(t);
    for (size_t j = 0; j < P; ++j) {  // a loop, not memmove: P is a handful
      out.stiffness[j] = k[j];
      out.damping[j] = d[j];
    }
  } else {
    compute(t, out.stiffness.data(), out.damping.data());
  }
}

void Curriculum::apply(long t, PendulumBatch& envs, SpringDampers& scratch) const {
  if (in_table(t)) envs.set_spring_dampers(table_, t);
  else CurriculumPolicy::apply(t, envs, scratch);
}

double Curriculum::level(long t) const {
  if (schedule_.max_value() <= 0 || finished(t)) return 0.0;
  size_t i = 0;
  const double g = weight(t, i);
  const auto& stages = schedule_.stages();
  const bool last = i + 1 == stages.size();
  double m = 0;
  for (int j = 0; j < schedule_.parts(); ++j) {
    const double next = last ? 0.0 : stages[i + 1].values[j];
    m = std::max(m, g * stages[i].values[j] + (1.0 - g) * next);
  }
  return m / schedule_.max_value();
}

nlohmann::json Curriculum::to_json() const {
  nlohmann::json stages = nlohmann::json::array();
  for (const auto& s : schedule_.stages())
    stages.push_back({{"values", s.values}, {"decay_step", s.decay_step}});
  return {{"type", "schedule"}, {"stages", stages}, {"decay", to_string(function_)},
          {"factor", factor_}, {"zeta", zeta_}};
}

Curriculum Curriculum::from_json_config(const nlohmann::json& j) {
  try {
    if (j.at("type").get<std::string>() != "schedule")
      throw UserError(fmt::format("curriculum state: type '{}' is not 'schedule'",
                                  j.at("type").get<std::string>()));
    std::vector<ScheduleStage> stages;
    for (const auto& s : j.at("stages"))
      stages.push_back({s.at("values").get<std::vector<double>>(), json_integer_as<long>(s.at("decay_step"), "curriculum state decay_step")});
    return Curriculum(Schedule(std::move(stages)),
                      parse_decay_function(j.at("decay").get<std::string>()),
                      j.at("factor").get<double>(), j.at("zeta").get<double>());
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("curriculum state: malformed schedule curriculum ({})", e.what()));
  }
}

void Curriculum::from_json(const nlohmann::json& j) {
  const Curriculum saved = from_json_config(j);
  auto mismatch = [&](const char* what, const std::string& a, const std::string& b) {
    throw UserError(fmt::format("curriculum state: saved {} {} differs from the configured {}",
                                what, a, b));
  };
  if (saved.schedule_ != schedule_)
    mismatch("schedule", saved.schedule_.to_string(), schedule_.to_string());
  if (saved.function_ != function_)
    mismatch("decay function", to_string(saved.function_), to_string(function_));
  if (saved.factor_ != factor_)
    mismatch("decay factor", fmt::format("{}", saved.factor_), fmt::format("{}", factor_));
  if (saved.zeta_ != zeta_)
    mismatch("damping ratio", fmt::format("{}", saved.zeta_), fmt::format("{}", zeta_));
  // Nothing else to restore: c(t) depends on t alone.
}

std::string Curriculum::describe() const {
  return fmt::format("schedule {} {} f={} zeta={}", schedule_.to_string(), to_string(function_),
                     factor_, zeta_);
}

}  // namespace nlinkrl
