#include "nlinkrl/eval/zone_report.hpp"

#include <algorithm>

#include <fmt/format.h>

namespace nlinkrl {

nlohmann::json zone_json(const PendulumModel& model, const ZoneSpec& spec, const ZoneResult& r,
                         const ZoneSource& source) {
  const std::string& an = spec.axis[0].name;
  const std::string& bn = spec.axis[1].name;
  const ModelOptions& mo = model.options();
  const int nx = spec.axis[0].cells, ny = spec.axis[1].cells;
  return {
      {"policy", source.policy},
      {"kind", source.kind},
      {"system", model.describe()},
      {"links", model.links()},
      {"model", {{"length_scale", mo.length_scale}, {"mass_scale", mo.mass_scale}, {"friction", mo.friction},
                 {"substeps", model.substeps()}}},
      {"axes", {an, bn}},
      {"units", {state_unit(an), state_unit(bn)}},
      {"grid", {nx, ny}},
      {"ranges", {{an, {spec.axis[0].lo, spec.axis[0].hi}}, {bn, {spec.axis[1].lo, spec.axis[1].hi}}}},
      {"tests_per_cell", spec.tests_per_cell},
      {"tests", static_cast<long long>(nx) * ny * spec.tests_per_cell},
      {"seed", spec.seed},
      {"x_init", spec.protocol.x_init},
      {"max_test_error", spec.protocol.max_test_error},
      {"test_error", test_error_name(spec.protocol.test_error)},
      {"n_eval", spec.protocol.n_eval},
      {"sensor_actuator", spec.protocol.sensor.to_json()},
      {"threshold", kZoneThreshold},
      {"cells_at_least_0_9", zone_cells(r)},
      {"area_at_least_0_9", zone_area(spec, r)},
      {"area_units", fmt::format("{} * {}", state_unit(an), state_unit(bn))},
      {"wall_seconds", r.wall_seconds},
      {"test_steps", r.test_steps},
      {"test_steps_per_second", r.test_steps / std::max(r.wall_seconds, 1e-9)},
      {"threads", source.threads},
      {"forward", source.forward},
      {"title", source.title},
      {"overlay", source.overlay.empty() ? nlohmann::json(nullptr) : nlohmann::json(source.overlay)},
  };
}

}  // namespace nlinkrl
