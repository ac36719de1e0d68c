#include "nlinkrl/eval/stability_zone.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <random>
#include <thread>

#include <fmt/format.h>

#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/eval/test_judge.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {

int state_index(const PendulumModel& model, const std::string& name) {
  const auto names = model.state_names();
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  std::string all;
  for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
  throw UserError(fmt::format("unknown state component '{}' for the {}-link system (one of: {})", name,
                              model.links(), all));
}

std::vector<std::pair<std::string, std::string>> default_zone_axes(int links) {
  if (links == 1) return {{"phi1", "phi1dot"}};
  if (links == 2) return {{"phi1", "phi2"}};
  return {{"phi1", "phi2"}, {"phi2", "phi3"}};
}

double default_zone_half_range(const PendulumModel& model, const std::string& name) {
  const int n = model.links();
  if (name == "x") return 2.0;
  if (name == "xdot") return 2.0;
  if (name.size() > 3 && name.compare(name.size() - 3, 3, "dot") == 0) return n == 1 ? 3.0 : 1.0;
  if (name == "phi1") return n == 1 ? 0.8 : (n == 2 ? 0.3 : 0.2);
  return n == 2 ? 0.3 : 0.4;
}

std::string state_unit(const std::string& name) {
  const bool rate = name.size() > 3 && name.compare(name.size() - 3, 3, "dot") == 0;
  const bool cart = name == "x" || name == "xdot";
  return cart ? (rate ? "m/s" : "m") : (rate ? "rad/s" : "rad");
}

void validate_zone(const PendulumModel& model, const ZoneSpec& spec) {
  for (const auto& a : spec.axis) {
    if (state_index(model, a.name) != a.index)
      throw UserError(fmt::format("axis '{}' has a wrong state index {}", a.name, a.index));
    if (!std::isfinite(a.lo) || !std::isfinite(a.hi) || !(a.lo < a.hi))
      throw UserError(fmt::format("empty range for {}: {:g}:{:g} (need lo < hi)", a.name, a.lo, a.hi));
    if (a.cells < 1) throw UserError(fmt::format("grid for {} must have >= 1 cells, got {}", a.name, a.cells));
  }
  if (spec.axis[0].index == spec.axis[1].index)
    throw UserError(fmt::format("the two zone axes are the same component '{}'", spec.axis[0].name));
  if (spec.tests_per_cell < 1)
    throw UserError(fmt::format("tests per cell must be >= 1, got {}", spec.tests_per_cell));
  TestJudge(spec.protocol, model.state_dim());  // throws unless n_eval >= 4
  if (spec.batch < 1) throw UserError(fmt::format("batch must be >= 1, got {}", spec.batch));
  spec.protocol.sensor.validate(model.state_dim());
}

Eigen::MatrixXd zone_cell_states(const PendulumModel& model, const ZoneSpec& spec, int ix, int iy) {
  const int d = model.state_dim();
  // The cell's own stream of the zone's seed (util/random.hpp: the same numbers under every
  // standard library, which <random>'s distributions do not promise).
  const std::uint64_t cell = splitmix64(splitmix64(0x5a0e5ULL ^ static_cast<std::uint64_t>(ix)) ^ static_cast<std::uint64_t>(iy));
  std::mt19937_64 rng = random_stream(spec.seed, cell);
  const double x0 = spec.protocol.x_init;
  const ZoneAxis& ax = spec.axis[0];
  const ZoneAxis& ay = spec.axis[1];
  const double wx = (ax.hi - ax.lo) / ax.cells, wy = (ay.hi - ay.lo) / ay.cells;
  Eigen::MatrixXd s(spec.tests_per_cell, d);
  for (int t = 0; t < spec.tests_per_cell; ++t)
    for (int c = 0; c < d; ++c)
      s(t, c) = c == ax.index   ? uniform(rng, ax.lo + ix * wx, ax.lo + (ix + 1) * wx)
                : c == ay.index ? uniform(rng, ay.lo + iy * wy, ay.lo + (iy + 1) * wy)
                                : uniform(rng, -x0, x0);
  return s;
}

std::uint64_t zone_cell_noise_seed(const ZoneSpec& spec, int ix, int iy) {
  return splitmix64(spec.seed ^ splitmix64(0x5e4503c0ULL ^ splitmix64(static_cast<std::uint64_t>(ix)) ^
                                           static_cast<std::uint64_t>(iy)));
}

namespace {

struct Shared {
  const PendulumModel& model;
  const ZoneSpec& spec;
  int cells = 0;
  std::atomic<int> next_cell{0};
};

struct WorkerOut {
  std::vector<int> passed;
  double test_steps = 0;
};

// One worker: a batch of slots, each running one test; finished slots are refilled.
void worker(Shared& sh, Controller& controller, int capacity, WorkerOut& out) {
  const PendulumModel& model = sh.model;
  const ZoneSpec& spec = sh.spec;
  const TestJudge judge(spec.protocol, model.state_dim());  // the same rule as evaluate_from
  const int d = model.state_dim();
  const int nx = spec.axis[0].cells;
  out.passed.assign(sh.cells, 0);

  // Sensors and actuator only when set (off: the loop is as before, bit for bit); row k's
  // follows the test in slot k, and is compacted with the batch.
  std::unique_ptr<SensorActuatorBatch> sensor;

  // Pending tests of the cell taken last.
  Eigen::MatrixXd pending;
  int pending_cell = -1, pending_next = 0;
  auto next_test = [&](double* row_out, int k, int rows, int& cell) -> bool {
    if (pending_cell < 0 || pending_next >= pending.rows()) {
      const int c = sh.next_cell.fetch_add(1);
      if (c >= sh.cells) return false;
      pending = zone_cell_states(model, spec, c % nx, c / nx);
      pending_cell = c;
      pending_next = 0;
    }
    for (int i = 0; i < d; ++i) row_out[k + static_cast<size_t>(i) * rows] = pending(pending_next, i);
    if (sensor) sensor->start(k, zone_cell_noise_seed(spec, pending_cell % nx, pending_cell / nx), pending_next);
    ++pending_next;
    cell = pending_cell;
    return true;
  };

  auto batch = std::make_unique<PendulumBatch>(model, capacity);
  int rows = capacity;
  if (spec.protocol.sensor.active())
    sensor = std::make_unique<SensorActuatorBatch>(spec.protocol.sensor, d, capacity, model.dt());
  std::vector<int> cell(rows, -1);
  std::vector<TestRecord> tests(rows);
  int active = 0;
  bool exhausted = false;
  batch->states().setZero();
  for (int k = 0; k < rows; ++k) {
    if (!next_test(batch->states().data(), k, rows, cell[k])) {
      exhausted = true;
      break;
    }
    ++active;
  }
  Eigen::VectorXd f(rows);

  while (active > 0) {
    if (sensor) {
      controller.forces(sensor->observe(batch->states()), f);
      batch->integrate(sensor->actuate(f).data());
    } else {
      controller.forces(batch->states(), f);
      batch->integrate(f.data());
    }
    double* s = batch->states().data();
    for (int k = 0; k < rows; ++k) {
      if (cell[k] < 0) continue;
      // Unlike evaluate_from, a test that has failed stops: a zone needs only pass or fail.
      judge.judge(batch->states(), k, tests[k]);
      if (!judge.finished(tests[k])) continue;
      if (judge.passed(tests[k])) ++out.passed[cell[k]];
      out.test_steps += tests[k].steps;
      tests[k] = TestRecord{};
      if (!exhausted && next_test(s, k, rows, cell[k])) continue;
      exhausted = true;
      cell[k] = -1;
      --active;
      for (int i = 0; i < d; ++i) s[k + static_cast<size_t>(i) * rows] = 0.0;  // park at the equilibrium
    }
    // Nothing left to refill with: shrink the batch as it empties.
    if (exhausted && active > 0 && active <= rows / 2 && rows > 16) {
      auto smaller = std::make_unique<PendulumBatch>(model, active);
      std::vector<int> c2(active);
      std::vector<TestRecord> t2(active);
      std::vector<int> kept;
      int j = 0;
      for (int k = 0; k < rows; ++k) {
        if (cell[k] < 0) continue;
        smaller->states().row(j) = batch->states().row(k);
        c2[j] = cell[k];
        t2[j] = tests[k];
        kept.push_back(k);
        ++j;
      }
      if (sensor) sensor->keep_rows(kept);
      batch = std::move(smaller);
      rows = active;
      cell.swap(c2);
      tests.swap(t2);
      f.resize(rows);
    }
  }
}

}  // namespace

ZoneResult run_zone(const PendulumModel& model, const ZoneSpec& spec, const std::vector<Controller*>& controllers) {
  validate_zone(model, spec);
  if (controllers.empty()) throw UserError("run_zone needs at least one controller");
  const auto t0 = std::chrono::steady_clock::now();
  Shared sh{model, spec};
  sh.cells = spec.axis[0].cells * spec.axis[1].cells;
  const long long total = static_cast<long long>(sh.cells) * spec.tests_per_cell;
  const int nthreads = static_cast<int>(std::min<long long>(controllers.size(), sh.cells));
  const int capacity = static_cast<int>(std::max<long long>(
      1, std::min<long long>(spec.batch, (total + nthreads - 1) / nthreads)));
  std::vector<WorkerOut> outs(nthreads);
  std::vector<std::exception_ptr> errors(nthreads);
  std::vector<std::thread> threads;
  for (int t = 1; t < nthreads; ++t)
    threads.emplace_back([&, t] {
      try {
        worker(sh, *controllers[t], capacity, outs[t]);
      } catch (...) {
        errors[t] = std::current_exception();
        sh.next_cell = sh.cells;  // stop the others soon
      }
    });
  try {
    worker(sh, *controllers[0], capacity, outs[0]);
  } catch (...) {
    errors[0] = std::current_exception();
    sh.next_cell = sh.cells;
  }
  for (auto& th : threads) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);

  ZoneResult r;
  r.cells_x = spec.axis[0].cells;
  r.cells_y = spec.axis[1].cells;
  r.tests_per_cell = spec.tests_per_cell;
  r.passed.assign(sh.cells, 0);
  for (const auto& o : outs) {
    for (int c = 0; c < sh.cells; ++c) r.passed[c] += o.passed[c];
    r.test_steps += o.test_steps;
  }
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

int zone_cells(const ZoneResult& r, double threshold) {
  int n = 0;
  for (int iy = 0; iy < r.cells_y; ++iy)
    for (int ix = 0; ix < r.cells_x; ++ix)
      if (r.fraction(ix, iy) >= threshold) ++n;
  return n;
}

double zone_area(const ZoneSpec& spec, const ZoneResult& r, double threshold) {
  const double cell = (spec.axis[0].hi - spec.axis[0].lo) / spec.axis[0].cells *
                      (spec.axis[1].hi - spec.axis[1].lo) / spec.axis[1].cells;
  return zone_cells(r, threshold) * cell;
}

std::string zone_csv(const ZoneSpec& spec, const ZoneResult& r) {
  const ZoneAxis& ax = spec.axis[0];
  const ZoneAxis& ay = spec.axis[1];
  std::string csv = fmt::format("{},{},tests,passed,fraction\n", ax.name, ay.name);
  const double wx = (ax.hi - ax.lo) / ax.cells, wy = (ay.hi - ay.lo) / ay.cells;
  for (int iy = 0; iy < ay.cells; ++iy)
    for (int ix = 0; ix < ax.cells; ++ix)
      csv += fmt::format("{:.9g},{:.9g},{},{},{:.6g}\n", ax.lo + (ix + 0.5) * wx, ay.lo + (iy + 0.5) * wy,
                         r.tests_per_cell, r.passed[iy * ax.cells + ix], r.fraction(ix, iy));
  return csv;
}

}  // namespace nlinkrl
