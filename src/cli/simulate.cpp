// nlinkrl simulate: integrate the model under a given force and print the trajectory as CSV.
#include <cmath>
#include <cstdio>
#include <memory>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/parse.hpp"

namespace nlinkrl::cli {
namespace {

struct SimulateOptions {
  ModelOptions model;
  std::string state;
  double force = 0;
  std::string force_csv;
  int steps = 500;
  int digits = 12;
};

int run_simulate(const SimulateOptions& o, bool steps_given, const CLI::App& app) {
  reject_ignored_model_flags(o.model, app);
  PendulumModel model(o.model);
  const int d = model.state_dim();
  std::vector<double> s0(d, 0.0);
  if (!o.state.empty()) {
    s0 = parse_double_list(o.state, "--state");
    if (static_cast<int>(s0.size()) != d)
      throw UserError(fmt::format("--state needs {} values (x, phi1..phi{}, xdot, phi1dot..phi{}dot) "
                                  "for {} links, got {}", d, model.links(), model.links(),
                                  model.links(), s0.size()));
  }
  std::vector<double> forces;
  int steps = o.steps;
  if (!o.force_csv.empty()) {
    forces = read_number_lines(o.force_csv, "--force-csv");
    if (forces.empty()) throw UserError(fmt::format("--force-csv: '{}' has no forces", o.force_csv));
    if (!steps_given) steps = static_cast<int>(forces.size());
    if (steps > static_cast<int>(forces.size()))
      throw UserError(fmt::format("--force-csv: '{}' has {} forces but --steps is {}", o.force_csv,
                                  forces.size(), steps));
  }
  if (steps < 0) throw UserError(fmt::format("--steps must be >= 0, got {}", steps));
  if (o.digits < 1 || o.digits > 17) throw UserError(fmt::format("--digits must be in 1..17, got {}", o.digits));

  PendulumBatch batch(model, 1);
  for (int i = 0; i < d; ++i) batch.states()(0, i) = s0[i];

  std::string header = "t";
  for (const auto& name : model.state_names()) header += "," + name;
  std::string out = header + "\n";
  auto row = [&](int step) {
    out += fmt::format("{:.10g}", step * model.dt());
    for (int i = 0; i < d; ++i) out += fmt::format(",{:.{}g}", batch.states()(0, i), o.digits);
    out += '\n';
  };
  row(0);
  for (int k = 1; k <= steps; ++k) {
    const double f = forces.empty() ? o.force : forces[k - 1];
    batch.integrate(&f);
    for (int i = 0; i < d; ++i)
      if (!std::isfinite(batch.states()(0, i)))
        throw UserError(fmt::format("state became non-finite at t = {:g} s (step {})", k * model.dt(), k));
    row(k);
    if (out.size() > (1u << 16)) {
      std::fputs(out.c_str(), stdout);
      out.clear();
    }
  }
  std::fputs(out.c_str(), stdout);
  return 0;
}

}  // namespace

void add_simulate(CLI::App& root, Runner& run) {
  auto o = std::make_shared<SimulateOptions>();
  auto* app = root.add_subcommand("simulate", "integrate the model and print the trajectory as CSV");
  add_model_options(*app, o->model);
  app->add_option("--state", o->state,
                  "initial state x,phi1..phiN,xdot,phi1dot..phiNdot (default all zero); "
                  "write --state=-0.1,... for a leading minus");
  auto* force = app->add_option("--force", o->force, "constant cart force [N]")->capture_default_str();
  app->add_option("--force-csv", o->force_csv, "file with one force [N] per line, one line per 0.02 s step")
      ->excludes(force);
  auto* steps = app->add_option("--steps", o->steps, "number of 0.02 s steps")->capture_default_str();
  app->add_option("--digits", o->digits, "significant digits of the states (17: every double exactly)")
      ->capture_default_str();
  app->callback([o, steps, app, &run] {
    const bool given = steps->count() > 0;
    run = [o, given, app] { return run_simulate(*o, given, *app); };
  });
}

}  // namespace nlinkrl::cli
