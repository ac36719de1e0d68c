#include "nlinkrl/curriculum/adaptive_curriculum.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlinkrl/curriculum/schedule.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/json_integer.hpp"

namespace nlinkrl {

void AdaptiveParams::check(const char* where, const char* name) const {
  auto fail = [&](const char* what, double v, const std::string& rule) {
    throw UserError(fmt::format("{}{}{} must be {}, got {}", where, name, what, rule, v));
  };
  if (!(min_step > 0 && min_step < 1)) fail("min_step", min_step, "in (0, 1)");
  if (!(max_step >= min_step && max_step < 1))
    fail("max_step", max_step, fmt::format("in [{}min_step {}, 1)", name, min_step));
  if (!(floor > 0 && floor < 1)) fail("floor", floor, "in (0, 1)");
}

int AdaptiveParams::max_rollouts() const {
  // Counted the way update() computes, so the bound is exact in floating point too.
  int n = 0;
  for (double l = 1.0; l >= floor; l *= 1.0 - min_step) ++n;
  return n;
}

bool AdaptiveParams::operator==(const AdaptiveParams& o) const {
  return min_step == o.min_step && max_step == o.max_step && floor == o.floor;
}

AdaptiveCurriculum::AdaptiveCurriculum(std::vector<double> control_values, AdaptiveParams params,
                                       double zeta, int links)
    : c0_(std::move(control_values)), params_(params), zeta_(zeta) {
  check_control_values(c0_, links, "adaptive curriculum control values");
  params_.check();
  check_damping_ratio(zeta_);
  // Nothing to withdraw: report it as finished from the start.
  if (std::all_of(c0_.begin(), c0_.end(), [](double c) { return c == 0.0; })) state_.level = 0.0;
}

void AdaptiveCurriculum::update(double score) {
  ++state_.rollouts;
  // Once off, the help stays off: evaluations test the unassisted system, and training after
  // the end must be bit-identical to training without a curriculum.
  if (state_.level == 0.0) return;
  // Never give help back, and always take some away: a level that can rise or hold stalls
  // where the agent leans on the last bit of help (measured: 0.1-0.2 for ever).
  const double s = std::isfinite(score) ? std::clamp(score, 0.0, 1.0) : 0.0;
  const double w = params_.min_step + (params_.max_step - params_.min_step) * s;
  const double next = state_.level * (1.0 - w);
  state_.level = next < params_.floor ? 0.0 : next;
}

void AdaptiveCurriculum::restore(const AdaptiveState& s) {
  if (!(s.level >= 0 && s.level <= 1) || (s.level != 0 && s.level < params_.floor))
    throw UserError(fmt::format("adaptive curriculum level must be 0 or in [floor {}, 1], got {}",
                                params_.floor, s.level));
  if (s.rollouts < 0)
    throw UserError(fmt::format("adaptive curriculum rollouts must be >= 0, got {}", s.rollouts));
  state_ = s;
}

void AdaptiveCurriculum::coefficients(long, SpringDampers& out) const {
  const size_t P = c0_.size();
  out.stiffness.resize(P);  // no allocation once out has held P values
  out.damping.resize(P);
  const double l = state_.level;
  for (size_t j = 0; j < P; ++j) {
    out.stiffness[j] = l * c0_[j];  // l == 0 gives exact zeros (c0 is finite)
    out.damping[j] = zeta_ * out.stiffness[j];
  }
}

nlohmann::json AdaptiveCurriculum::to_json() const {
  return {{"type", "adaptive"},
          {"control_values", c0_},
          {"zeta", zeta_},
          {"min_step", params_.min_step},
          {"max_step", params_.max_step},
          {"floor", params_.floor},
          {"state", {{"level", state_.level}, {"rollouts", state_.rollouts}}}};
}

AdaptiveCurriculum AdaptiveCurriculum::from_json_config(const nlohmann::json& j) {
  try {
    if (j.at("type").get<std::string>() != "adaptive")
      throw UserError(fmt::format("curriculum state: type '{}' is not 'adaptive'",
                                  j.at("type").get<std::string>()));
    AdaptiveParams p;
    p.min_step = j.at("min_step").get<double>();
    p.max_step = j.at("max_step").get<double>();
    p.floor = j.at("floor").get<double>();
    AdaptiveCurriculum a(j.at("control_values").get<std::vector<double>>(), p,
                         j.at("zeta").get<double>());
    const auto& s = j.at("state");
    a.restore({s.at("level").get<double>(), json_integer_as<long>(s.at("rollouts"), "curriculum state rollouts")});
    return a;
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("curriculum state: malformed adaptive curriculum ({})", e.what()));
  }
}

void AdaptiveCurriculum::from_json(const nlohmann::json& j) {
  const AdaptiveCurriculum saved = from_json_config(j);
  if (saved.c0_ != c0_ || saved.params_ != params_ || saved.zeta_ != zeta_)
    throw UserError(fmt::format("curriculum state: saved '{}' differs from the configured '{}'",
                                saved.describe(), describe()));
  state_ = saved.state_;
}

std::string AdaptiveCurriculum::describe() const {
  return fmt::format("adaptive {} zeta={} min_step={} max_step={} floor={} (level {})",
                     fmt::join(c0_, ","), zeta_, params_.min_step, params_.max_step,
                     params_.floor, state_.level);
}

}  // namespace nlinkrl
