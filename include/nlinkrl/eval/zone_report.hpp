// zone.json: what a zone was computed for and what it found, the one layout `nlinkrl zone`
// writes and tools/plot_zone.py and the docs read (threshold kZoneThreshold).
#pragma once

#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/stability_zone.hpp"

namespace nlinkrl {

// What the zone's caller knows and the zone does not: the policy and how it was run.
struct ZoneSource {
  std::string policy;   // the policy file's path
  std::string kind;     // its meta "kind" ("ppo", "lqr", ...)
  std::string title;    // the plot's title
  std::string forward;  // which forward path ran it (PolicyController::description)
  std::string overlay;  // a zone.csv whose contour is drawn on top; "" none
  std::size_t threads = 1;
};

nlohmann::json zone_json(const PendulumModel& model, const ZoneSpec& spec, const ZoneResult& result,
                         const ZoneSource& source);

}  // namespace nlinkrl
