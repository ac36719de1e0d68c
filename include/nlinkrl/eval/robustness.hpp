// The robustness report (`nlinkrl robustness`): the share of the 2.3 tests a controller passes
// on systems that differ from the one it was made for - the paper's modified systems (3.2,
// Fig. 6) generalised to a grid. The grid is a list of named conditions, each a change to the
// nominal system; every controller runs the same tests (same initial states) under every
// condition, so the columns compare like with like.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/controller.hpp"
#include "nlinkrl/eval/evaluator.hpp"

namespace nlinkrl {

// What a condition may change: the model, and the sensors and actuator between it and the
// controller (eval/sensor_actuator.hpp; nominal: off).
struct RobustnessSystem {
  ModelOptions model;
  SensorActuator sensor;
};

struct RobustnessCondition {
  std::string name;    // unique, e.g. "length x1.2", "f_rel 0.02"
  std::string family;  // "nominal", "length", "mass", "friction", "delay", "noise" (the figure's panels)
  double value = 0;    // the family's quantity: a factor on the nominal, f_rel, periods or sigma
  std::function<void(RobustnessSystem&)> apply;  // nominal -> this condition
};

// One panel of the figure: a family's axis label and where the nominal system sits on it;
// `categorical`: its values are drawn evenly spaced (0, 1e-3, 1e-2), not on a linear axis.
struct RobustnessFamily {
  std::string name, label;
  double nominal_value = 0;
  bool categorical = false;
};

// The model-error grid: the nominal system; link length and link mass x{0.8, 0.9, 1.1, 1.2} of
// the nominal one, one at a time; joint friction f_rel 0, 0.01, 0.02 at the nominal law and
// epsilon (the nominal f_rel itself is the nominal condition); an actuation delay of 1 and 2
// control periods; observation noise sigma 1e-3 and 1e-2 on every state component (each on
// the nominal model, with everything else off).
std::vector<RobustnessCondition> model_error_conditions(const ModelOptions& nominal);
std::vector<RobustnessFamily> model_error_families(const ModelOptions& nominal);

// A controller to test, one instance per worker thread (each has its own scratch).
struct RobustnessSubject {
  std::string label;  // "policy", "reference"
  std::string file;   // where it came from (a path, or a description)
  std::vector<Controller*> per_thread;
};

struct RobustnessCell {
  int tests = 0, passed = 0;
  double seconds = 0;
  double share() const { return tests > 0 ? static_cast<double>(passed) / tests : 0.0; }
};

struct RobustnessResult {
  std::vector<std::vector<RobustnessCell>> cells;  // [condition][subject]
  double wall_seconds = 0;
};

// Runs every (condition, subject) pair as one evaluation of protocol `p` (with the condition's
// sensor and actuator; noise from `seed`, the same for every subject) from
// test_initial_states(nominal, p, seed), on min(threads, pairs) threads (the subjects'
// per_thread sizes, which must be equal). `done(condition, subject, cell)` is called after each
// pair, one call at a time, in completion order. The result does not depend on the threads.
// UserError for an unknown or duplicate condition name or a condition's invalid model.
RobustnessResult run_robustness(const PendulumModel& nominal, const EvalProtocol& p, std::uint64_t seed,
                                const std::vector<RobustnessCondition>& conditions,
                                const std::vector<RobustnessSubject>& subjects,
                                const std::function<void(size_t, size_t, const RobustnessCell&)>& done = {});

// robustness.csv: one row per condition: condition,family,value, then per subject
// <label>_passed,<label>_tests,<label>_share.
std::string robustness_csv(const std::vector<RobustnessCondition>& conditions,
                           const std::vector<RobustnessSubject>& subjects, const RobustnessResult& r);
// robustness.json: the system, protocol, seed, subjects, families and the same table.
nlohmann::json robustness_json(const PendulumModel& nominal, const EvalProtocol& p, std::uint64_t seed,
                               const std::vector<RobustnessCondition>& conditions,
                               const std::vector<RobustnessFamily>& families,
                               const std::vector<RobustnessSubject>& subjects, const RobustnessResult& r);

}  // namespace nlinkrl
