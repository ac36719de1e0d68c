#include "nlinkrl/curriculum/schedule.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/parse.hpp"

namespace nlinkrl {
namespace {

// Decay steps are timesteps: whole, positive, and far below where double loses integers.
long parse_decay_step(const std::string& token, const std::string& what) {
  const double v = parse_double(token, what);
  if (v != std::floor(v) || std::abs(v) > 1e15)
    throw UserError(fmt::format("{}: '{}' is not a whole number of timesteps", what, v));
  return static_cast<long>(v);
}

std::string join(const std::vector<double>& v) {
  return fmt::format("{}", fmt::join(v, ","));
}

}  // namespace

void check_control_values(const std::vector<double>& values, int links, const std::string& what) {
  if (links > 0 && values.size() != static_cast<size_t>(links) + 1)
    throw UserError(fmt::format("{} [{}]: needs {} values (cart + {} joints), got {}", what,
                                join(values), links + 1, links, values.size()));
  if (links <= 0 && values.size() < 2)
    throw UserError(fmt::format("{} [{}]: needs cart + at least 1 joint value, got {}", what,
                                join(values), values.size()));
  // 1e6 N/m (N m/rad) is far above any assistance the paper uses (<= 10) and keeps the
  // spring's own frequency within what a 0.02 s step can integrate at all.
  for (double c : values)
    if (!std::isfinite(c) || c < 0 || c > 1e6)
      throw UserError(
          fmt::format("{} [{}]: control value {} must be in 0..1e6", what, join(values), c));
}

Schedule::Schedule(std::vector<ScheduleStage> stages, int links) : stages_(std::move(stages)) {
  if (stages_.empty()) throw UserError("curriculum schedule is empty (no stage)");
  if (links <= 0) links = static_cast<int>(stages_.front().values.size()) - 1;
  for (size_t i = 0; i < stages_.size(); ++i) {
    const ScheduleStage& s = stages_[i];
    const std::string what = fmt::format("curriculum stage {} control values", i + 1);
    check_control_values(s.values, links, what);
    if (s.decay_step <= 0)
      throw UserError(fmt::format("curriculum stage {}: decay step must be > 0, got {}", i + 1,
                                  s.decay_step));
    if (i > 0 && s.decay_step <= stages_[i - 1].decay_step)
      throw UserError(fmt::format(
          "curriculum decay steps must increase: stage {} ends at {}, not after stage {} ({})",
          i + 1, s.decay_step, i, stages_[i - 1].decay_step));
    for (double c : s.values) max_value_ = std::max(max_value_, c);
  }
}

Schedule Schedule::from_values(const std::vector<double>& values, long decay_step, int links) {
  return Schedule({ScheduleStage{values, decay_step}}, links);
}

Schedule Schedule::from_values(const std::string& values, long decay_step, int links) {
  return from_values(parse_double_list(values, "curriculum control values"), decay_step, links);
}

Schedule Schedule::parse(const std::string& text, int links) {
  if (text.find_first_not_of(" \t") == std::string::npos)
    throw UserError("curriculum schedule is empty (expected e.g. '1,8@5000;0.5,4@9000')");
  std::vector<ScheduleStage> stages;
  size_t start = 0;
  while (true) {
    const size_t semi = text.find(';', start);
    const std::string token = text.substr(start, semi - start);
    const std::string what = fmt::format("curriculum stage {} '{}'", stages.size() + 1, token);
    const size_t at = token.find('@');
    if (at == std::string::npos || token.find('@', at + 1) != std::string::npos)
      throw UserError(fmt::format("{}: expected VALUES@DECAY_STEP, e.g. '1,8@5000'", what));
    ScheduleStage s;
    s.values = parse_double_list(token.substr(0, at), what);
    s.decay_step = parse_decay_step(token.substr(at + 1), what + " decay step");
    stages.push_back(std::move(s));
    if (semi == std::string::npos) break;
    start = semi + 1;
  }
  return Schedule(std::move(stages), links);
}

size_t Schedule::stage_at(long t) const {
  // A handful of stages: a linear scan beats anything cleverer.
  size_t i = 0;
  while (i < stages_.size() && t >= stages_[i].decay_step) ++i;
  return i;
}

std::string Schedule::to_string() const {
  std::string out;
  for (size_t i = 0; i < stages_.size(); ++i) {
    if (i > 0) out += ';';
    out += fmt::format("{}@{}", join(stages_[i].values), stages_[i].decay_step);
  }
  return out;
}

bool Schedule::operator==(const Schedule& o) const {
  if (stages_.size() != o.stages_.size()) return false;
  for (size_t i = 0; i < stages_.size(); ++i)
    if (stages_[i].values != o.stages_[i].values ||
        stages_[i].decay_step != o.stages_[i].decay_step)
      return false;
  return true;
}

}  // namespace nlinkrl
