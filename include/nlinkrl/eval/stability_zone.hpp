// Stability zones (paper 3.1-3.2, Figs. 5-6): a grid over two state components; in each cell
// `tests_per_cell` tests of the 2.3 protocol, each from the two axis values drawn uniformly
// inside the cell and every other component uniformly in +-x_init. Cell value = fraction of
// passed tests.
//
// Speed: each worker thread keeps one PendulumBatch of `batch` slots; the controller is called
// once per step for the whole batch. A test that fails (blow-up, or an error >= chi_test in the
// last quarter) or that completes its n_eval steps frees its slot at once, and the slot is
// refilled with the next pending test (tests are handed out cell by cell from a shared
// counter, so the threads balance themselves). When no tests are pending the batch is
// compacted as it empties. Every row evolves exactly as it would in evaluate_from(): the
// dynamics do not depend on a row's position or on K, and the pass/fail rule is the same
// TestJudge.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/controller.hpp"
#include "nlinkrl/eval/evaluator.hpp"

namespace nlinkrl {

struct ZoneAxis {
  std::string name;  // state component name (PendulumModel::state_names())
  int index = 0;     // its column in the state
  double lo = 0, hi = 0;
  int cells = 41;
};

struct ZoneSpec {
  ZoneAxis axis[2];
  int tests_per_cell = 100;
  std::uint64_t seed = 1;
  EvalProtocol protocol;  // n_eval, x_init, chi_test, blowup, test_error, sensor (n_test / required unused)
  int batch = 4096;       // slots per worker thread
};

struct ZoneResult {
  int cells_x = 0, cells_y = 0, tests_per_cell = 0;
  std::vector<int> passed;      // per cell, index = iy * cells_x + ix
  double wall_seconds = 0;
  double test_steps = 0;        // simulated steps summed over all tests
  double fraction(int ix, int iy) const {
    return static_cast<double>(passed[iy * cells_x + ix]) / tests_per_cell;
  }
};

// Column of a state component by name; UserError naming it and the valid names otherwise.
int state_index(const PendulumModel& model, const std::string& name);
// Default zone axes of the paper: phi1 x phi1dot (1 link), phi1 x phi2 (2 links),
// phi1 x phi2 and phi2 x phi3 (3 links; more links: the same two maps).
std::vector<std::pair<std::string, std::string>> default_zone_axes(int links);
// A default range (half-width) per component, wide enough to show the zone's edge.
double default_zone_half_range(const PendulumModel& model, const std::string& name);
// Units of a component for plots: "m", "rad", "m/s", "rad/s".
std::string state_unit(const std::string& name);

// Validates the spec (ranges lo < hi and finite, cells >= 1, tests >= 1); UserError otherwise.
void validate_zone(const PendulumModel& model, const ZoneSpec& spec);

// Initial states of one cell (tests_per_cell rows), a pure function of (seed, cell).
Eigen::MatrixXd zone_cell_states(const PendulumModel& model, const ZoneSpec& spec, int ix, int iy);

// The seed of one cell's observation noise: its test t draws from
// random_stream(seed, sensor_noise_stream(t)), as evaluate_from(.., seed) does for its test t.
std::uint64_t zone_cell_noise_seed(const ZoneSpec& spec, int ix, int iy);

// Runs the zone with one worker thread per controller (each controller used by one thread
// only; each thread should have its own copy of the policy). Controllers must be row-wise:
// a row's force may not depend on the other rows of the batch.
ZoneResult run_zone(const PendulumModel& model, const ZoneSpec& spec, const std::vector<Controller*>& controllers);

// A cell belongs to the zone when at least this fraction of its tests pass (paper 3.1).
inline constexpr double kZoneThreshold = 0.9;
// Cells whose fraction is >= threshold, and their area (axis units^2).
int zone_cells(const ZoneResult& result, double threshold = kZoneThreshold);
double zone_area(const ZoneSpec& spec, const ZoneResult& result, double threshold = kZoneThreshold);

// The CSV of a zone: header "<ax>,<ay>,tests,passed,fraction", one row per cell (cell centres).
std::string zone_csv(const ZoneSpec& spec, const ZoneResult& result);

}  // namespace nlinkrl
