#include "nlinkrl/curriculum/adaptive_curriculum.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlinkrl/curriculum/schedule.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

void AdaptiveParams::check() const {
  auto fail = [](const char* what, double v, const std::string& rule) {
    throw UserError(fmt::format("adaptive curriculum {} must be {}, got {}", what, rule, v));
  };
  if (!std::isfinite(threshold)) fail("threshold", threshold, "finite");
  if (!std::isfinite(lower_threshold) || lower_threshold > threshold)
    fail("lower threshold", lower_threshold, fmt::format("finite and <= threshold {}", threshold));
  if (!(step > 0 && step < 1)) fail("step", step, "in (0, 1)");
  if (!(restore >= 0 && restore <= 1)) fail("restore", restore, "in [0, 1]");
  if (!(floor >= 0 && floor < 1)) fail("floor", floor, "in [0, 1)");
}

bool AdaptiveParams::operator==(const AdaptiveParams& o) const {
  return threshold == o.threshold && lower_threshold == o.lower_threshold && step == o.step &&
         restore == o.restore && floor == o.floor;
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
  if (state_.level == 0.0 || !std::isfinite(score)) return;
  if (score >= params_.threshold) {
    const double next = state_.level * (1.0 - params_.step);
    state_.level = next < params_.floor ? 0.0 : next;
  } else if (score < params_.lower_threshold) {
    state_.level = std::min(1.0, state_.level + params_.restore);
  }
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
          {"threshold", params_.threshold},
          {"lower_threshold", params_.lower_threshold},
          {"step", params_.step},
          {"restore", params_.restore},
          {"floor", params_.floor},
          {"state", {{"level", state_.level}, {"rollouts", state_.rollouts}}}};
}

AdaptiveCurriculum AdaptiveCurriculum::from_json_config(const nlohmann::json& j) {
  try {
    if (j.at("type").get<std::string>() != "adaptive")
      throw UserError(fmt::format("curriculum state: type '{}' is not 'adaptive'",
                                  j.at("type").get<std::string>()));
    AdaptiveParams p;
    p.threshold = j.at("threshold").get<double>();
    p.lower_threshold = j.at("lower_threshold").get<double>();
    p.step = j.at("step").get<double>();
    p.restore = j.at("restore").get<double>();
    p.floor = j.at("floor").get<double>();
    AdaptiveCurriculum a(j.at("control_values").get<std::vector<double>>(), p,
                         j.at("zeta").get<double>());
    const auto& s = j.at("state");
    a.restore({s.at("level").get<double>(), s.at("rollouts").get<long>()});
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
  return fmt::format(
      "adaptive {} zeta={} threshold={} lower={} step={} restore={} floor={} (level {})",
      fmt::join(c0_, ","), zeta_, params_.threshold, params_.lower_threshold, params_.step,
      params_.restore, params_.floor, state_.level);
}

}  // namespace nlinkrl
