#include "nlinkrl/eval/robustness.hpp"

#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

namespace {
constexpr double kScaleFactors[] = {0.8, 0.9, 1.1, 1.2};
constexpr double kFrictions[] = {0.0, 0.01, 0.02};
constexpr int kDelays[] = {1, 2};
constexpr double kNoiseSigmas[] = {1e-3, 1e-2};
}  // namespace

std::vector<RobustnessCondition> model_error_conditions(const ModelOptions& nominal) {
  std::vector<RobustnessCondition> c;
  c.push_back({"nominal", "nominal", 1.0, [](RobustnessSystem&) {}});
  for (const double k : kScaleFactors)
    c.push_back({fmt::format("length x{:g}", k), "length", k, [k](RobustnessSystem& s) { s.model.length_scale *= k; }});
  for (const double k : kScaleFactors)
    c.push_back({fmt::format("mass x{:g}", k), "mass", k, [k](RobustnessSystem& s) { s.model.mass_scale *= k; }});
  for (const double f : kFrictions) {
    if (f == nominal.friction) continue;  // that is the nominal system
    c.push_back({fmt::format("f_rel {:g}", f), "friction", f, [f](RobustnessSystem& s) { s.model.friction = f; }});
  }
  for (const int d : kDelays)
    c.push_back({fmt::format("delay {}", d), "delay", static_cast<double>(d),
                 [d](RobustnessSystem& s) { s.sensor.delay = d; }});
  for (const double sigma : kNoiseSigmas)
    c.push_back({fmt::format("noise {:g}", sigma), "noise", sigma,
                 [sigma](RobustnessSystem& s) { s.sensor.noise = {sigma}; }});
  return c;
}

std::vector<RobustnessFamily> model_error_families(const ModelOptions& nominal) {
  return {{"length", "link length (factor on the nominal)", 1.0},
          {"mass", "link mass (factor on the nominal)", 1.0},
          {"friction", fmt::format("joint friction f_rel ({} law, eps = {:g} rad/s)", nominal.friction_law,
                                   nominal.friction_eps),
           nominal.friction},
          {"delay", "actuation delay (control periods)", 0.0},
          {"noise", "observation noise sigma (every component)", 0.0, true}};
}

RobustnessResult run_robustness(const PendulumModel& nominal, const EvalProtocol& p, std::uint64_t seed,
                                const std::vector<RobustnessCondition>& conditions,
                                const std::vector<RobustnessSubject>& subjects,
                                const std::function<void(size_t, size_t, const RobustnessCell&)>& done) {
  if (conditions.empty() || subjects.empty()) throw UserError("a robustness report needs conditions and controllers");
  const size_t threads_given = subjects.front().per_thread.size();
  for (const auto& s : subjects)
    if (s.per_thread.size() != threads_given || threads_given == 0)
      throw UserError("every controller of a robustness report needs one instance per thread");
  // Every condition's model first: a bad one fails before any work.
  std::set<std::string> names;
  std::vector<PendulumModel> models;
  std::vector<EvalProtocol> protocols;
  for (const auto& c : conditions) {
    if (!names.insert(c.name).second) throw UserError(fmt::format("robustness condition '{}' is given twice", c.name));
    RobustnessSystem sys{nominal.options(), p.sensor};
    c.apply(sys);
    try {
      models.emplace_back(sys.model, nominal.task());
      protocols.push_back(p);
      protocols.back().sensor = sys.sensor;
      protocols.back().sensor.validate(nominal.state_dim());
    } catch (const UserError& e) {
      throw UserError(fmt::format("robustness condition '{}': {}", c.name, e.what()));
    }
  }
  const Eigen::MatrixXd starts = test_initial_states(nominal, p, seed);
  const auto t0 = std::chrono::steady_clock::now();
  RobustnessResult r;
  r.cells.assign(conditions.size(), std::vector<RobustnessCell>(subjects.size()));
  const size_t pairs = conditions.size() * subjects.size();
  const size_t nthreads = std::min(threads_given, pairs);
  std::atomic<size_t> next{0};
  std::mutex report;
  std::vector<std::exception_ptr> errors(nthreads);
  auto worker = [&](size_t t) {
    try {
      for (size_t job; (job = next++) < pairs;) {
        const size_t ci = job / subjects.size(), si = job % subjects.size();
        const auto j0 = std::chrono::steady_clock::now();
        const EvalResult e = evaluate_from(models[ci], *subjects[si].per_thread[t], protocols[ci], starts, seed);
        RobustnessCell& cell = r.cells[ci][si];
        cell.tests = e.tests;
        cell.passed = e.passed;
        cell.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - j0).count();
        if (done) {
          std::lock_guard<std::mutex> lock(report);
          done(ci, si, cell);
        }
      }
    } catch (...) {
      errors[t] = std::current_exception();
      next = pairs;  // the others stop after their current pair
    }
  };
  std::vector<std::thread> pool;
  for (size_t t = 1; t < nthreads; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

std::string robustness_csv(const std::vector<RobustnessCondition>& conditions,
                           const std::vector<RobustnessSubject>& subjects, const RobustnessResult& r) {
  std::string csv = "condition,family,value";
  for (const auto& s : subjects) csv += fmt::format(",{0}_passed,{0}_tests,{0}_share", s.label);
  csv += "\n";
  for (size_t c = 0; c < conditions.size(); ++c) {
    csv += fmt::format("{},{},{:g}", conditions[c].name, conditions[c].family, conditions[c].value);
    for (size_t s = 0; s < subjects.size(); ++s) {
      const RobustnessCell& cell = r.cells[c][s];
      csv += fmt::format(",{},{},{:.6g}", cell.passed, cell.tests, cell.share());
    }
    csv += "\n";
  }
  return csv;
}

nlohmann::json robustness_json(const PendulumModel& nominal, const EvalProtocol& p, std::uint64_t seed,
                               const std::vector<RobustnessCondition>& conditions,
                               const std::vector<RobustnessFamily>& families,
                               const std::vector<RobustnessSubject>& subjects, const RobustnessResult& r) {
  nlohmann::json j;
  j["system"] = nominal.describe();
  j["links"] = nominal.links();
  j["protocol"] = {{"tests", p.n_test},
                   {"n_eval", p.n_eval},
                   {"x_init", p.x_init},
                   {"max_test_error", p.max_test_error},
                   {"test_error", test_error_name(p.test_error)},
                   {"seed", seed},
                   {"same_initial_states", true}};
  j["subjects"] = nlohmann::json::array();
  for (const auto& s : subjects) j["subjects"].push_back({{"label", s.label}, {"file", s.file}});
  j["families"] = nlohmann::json::array();
  for (const auto& f : families)
    j["families"].push_back(
        {{"name", f.name}, {"label", f.label}, {"nominal_value", f.nominal_value}, {"categorical", f.categorical}});
  j["conditions"] = nlohmann::json::array();
  for (size_t c = 0; c < conditions.size(); ++c) {
    nlohmann::json row = {{"name", conditions[c].name}, {"family", conditions[c].family},
                          {"value", conditions[c].value}};
    RobustnessSystem sys{nominal.options(), p.sensor};
    conditions[c].apply(sys);
    row["sensor_actuator"] = sys.sensor.to_json();
    for (size_t s = 0; s < subjects.size(); ++s) {
      const RobustnessCell& cell = r.cells[c][s];
      row[subjects[s].label] = {{"passed", cell.passed}, {"tests", cell.tests}, {"share", cell.share()}};
    }
    j["conditions"].push_back(row);
  }
  j["wall_seconds"] = r.wall_seconds;
  return j;
}

}  // namespace nlinkrl
