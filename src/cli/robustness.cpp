// nlinkrl robustness: the share of the 2.3 tests a policy passes over a grid of model errors,
// actuation delays and observation noise
// (eval/robustness), beside the LQR reference for the same system or another policy file;
// robustness.csv + robustness.json + robustness.png (tools/plot_robustness.py).
#include <cstdio>
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nlinkrl/eval/lqr.hpp"
#include "nlinkrl/eval/robustness.hpp"
#include "nlinkrl/io/lqr_policy.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/threads.hpp"

namespace nlinkrl::cli {
namespace {

namespace fs = std::filesystem;

struct RobustnessFlags {
  std::string policy, against, out = "robustness", plot_script, test_error;
  int tests = 0, n_eval = EvalProtocol{}.n_eval, threads = 2;
  std::uint64_t seed = 12345;
  bool no_plot = false, torchscript = false;
};

// One loaded controller file and its per-thread instances.
struct RobustnessController {
  LoadedPolicy loaded;
  std::vector<std::unique_ptr<Controller>> owned;
  std::string forward;
};

void make_instances(RobustnessController& c, int threads, bool torchscript) {
  for (int t = 0; t < threads; ++t) {
    PolicyController pc =
        make_policy_controller(c.loaded, torchscript ? ForwardPath::kTorchScript : ForwardPath::kFast, t > 0);
    if (t == 0) c.forward = pc.description;
    c.owned.push_back(std::move(pc.controller));
  }
}

RobustnessSubject subject_of(const std::string& label, const std::string& file, const RobustnessController& c) {
  RobustnessSubject s{label, file, {}};
  for (const auto& o : c.owned) s.per_thread.push_back(o.get());
  return s;
}

int run_robustness_cmd(const RobustnessFlags& f, const CLI::App& app) {
  use_threads(1);
  if (f.threads < 1 || f.threads > 64) throw UserError(fmt::format("--threads must be in 1..64, got {}", f.threads));
  if (f.n_eval < 4 || f.n_eval > 10000000)
    throw UserError(fmt::format("--n-eval must be in 4..10000000 steps, got {}", f.n_eval));
  if (app.count("--tests") && (f.tests < 1 || f.tests > 100000))
    throw UserError(fmt::format("--tests must be in 1..100000, got {}", f.tests));
  RobustnessController policy{load_policy(f.policy), {}, {}};
  const ModelOptions options = model_options_from_meta(policy.loaded.meta);
  const TaskParams task = task_from_meta(policy.loaded.meta);
  const PendulumModel nominal(options, task);
  EvalProtocol p = EvalProtocol::of(nominal);
  p.n_test = app.count("--tests") ? f.tests : n_test_from_meta(policy.loaded.meta);
  p.n_eval = f.n_eval;
  p.test_error = policy_test_error(policy.loaded.meta, f.test_error, app);

  // The reference: --against, else the LQR design `nlinkrl lqr --config` makes for this model
  // and task (default weights), as the same policy-file controller.
  RobustnessController reference;
  std::string reference_file;
  if (!f.against.empty()) {
    reference.loaded = load_policy(f.against);
    require_links(reference.loaded, nominal.links());
    reference_file = f.against;
  } else {
    const LqrWeights w;
    const LqrDesign d = design_lqr(nominal, w);
    if (!(d.spectral_radius < 1)) throw UserError("the LQR reference's closed loop is not stable");
    nlohmann::json meta = lqr_meta(nominal, w, d);
    record_test_error(meta, p.test_error);
    reference.loaded = in_memory_policy(lqr_module(d.K, task.force_max), meta);
    reference_file = fmt::format("LQR for the policy's system (nlinkrl lqr, Q = diag({:g} positions, {:g} rates), "
                                 "R = {:g})",
                                 w.q_pos, w.q_vel, w.r);
  }
  const auto conditions = model_error_conditions(options);
  const auto families = model_error_families(options);
  const int threads = std::min<int>(f.threads, static_cast<int>(2 * conditions.size()));
  make_instances(policy, threads, f.torchscript);
  make_instances(reference, threads, f.torchscript);
  const std::vector<RobustnessSubject> subjects = {subject_of("policy", f.policy, policy),
                                                   subject_of("reference", reference_file, reference)};
  std::error_code ec;
  fs::create_directories(f.out, ec);
  if (ec || !fs::is_directory(f.out)) throw UserError(fmt::format("--out: cannot create directory '{}'", f.out));
  const std::string script =
      f.no_plot ? "" : find_tool_script(f.plot_script, "NLINKRL_PLOT_ROBUSTNESS", "plot_robustness.py");

  fmt::print("robustness of {} ({}): {} conditions x 2 controllers, {} tests of {} steps each (seed {}, "
             "test_error = {}), {} thread(s)\n",
             f.policy, nominal.describe(), conditions.size(), p.n_test, p.n_eval, f.seed, test_error_name(p.test_error),
             threads);
  fmt::print("  policy:    {}\n  reference: {}\n    {}\n", policy.forward, reference_file, reference.forward);
  std::fflush(stdout);
  size_t finished = 0;
  const RobustnessResult r =
      run_robustness(nominal, p, f.seed, conditions, subjects, [&](size_t c, size_t s, const RobustnessCell& cell) {
        fmt::print("  [{:>2}/{}] {:<12} {:<9} passed {:>4}/{} ({:.1f} s)\n", ++finished,
                   conditions.size() * subjects.size(), conditions[c].name, subjects[s].label, cell.passed,
                   cell.tests, cell.seconds);
        std::fflush(stdout);
      });
  const fs::path dir(f.out);
  write_file_atomic((dir / "robustness.csv").string(), robustness_csv(conditions, subjects, r));
  nlohmann::json j = robustness_json(nominal, p, f.seed, conditions, families, subjects, r);
  j["subjects"][0]["forward"] = policy.forward;
  j["subjects"][1]["forward"] = reference.forward;
  j["title"] = fmt::format("{}: {} vs {}", nominal.describe(), fs::path(f.policy).filename().string(),
                           f.against.empty() ? std::string("LQR") : fs::path(f.against).filename().string());
  write_file_atomic((dir / "robustness.json").string(), j.dump(2) + "\n");
  fmt::print("{:<12} {:>8} {:>10}\n", "condition", "policy", "reference");
  for (size_t c = 0; c < conditions.size(); ++c)
    fmt::print("{:<12} {:>8.2f} {:>10.2f}\n", conditions[c].name, r.cells[c][0].share(), r.cells[c][1].share());
  fmt::print("wrote {}/robustness.csv, robustness.json ({:.1f} s)\n", f.out, r.wall_seconds);
  if (f.no_plot) return 0;
  if (script.empty()) {
    fmt::print(stderr, "nlinkrl: error: no robustness.png: tools/plot_robustness.py not found (robustness.csv and "
                       "robustness.json are written)\n");
    return 2;
  }
  const ScriptResult plot = run_python_script(
      script, {(dir / "robustness.json").string(), "--out", (dir / "robustness.png").string()});
  std::fwrite(plot.output.data(), 1, plot.output.size(), stdout);
  if (plot.exit_code != 0) {
    fmt::print(stderr, "nlinkrl: error: no robustness.png: {} (robustness.csv and robustness.json are written)\n",
               plot.error_line(script));
    return 2;
  }
  return 0;
}

}  // namespace

void add_robustness(CLI::App& root, Runner& run) {
  auto f = std::make_shared<RobustnessFlags>();
  auto* app = root.add_subcommand(
      "robustness",
      "share of the 2.3 tests passed under model errors (length, mass, friction), actuation delay and "
      "observation noise, beside LQR");
  app->add_option("policy", f->policy, "policy file (policy.pt)")->required();
  app->add_option("--against", f->against,
                  "other policy file for the same number of links to compare with (default: the LQR reference "
                  "designed for the policy's system)");
  app->add_option("--out", f->out, "output directory (robustness.csv, robustness.json, robustness.png)")
      ->capture_default_str();
  app->add_option("--tests", f->tests, "tests per condition and controller (default: n_test of the policy's task)");
  app->add_option("--seed", f->seed, "seed of the tests' initial states (the same for every condition)")
      ->capture_default_str();
  app->add_option("--n-eval", f->n_eval, "steps per test")->capture_default_str();
  add_test_error_option(*app, f->test_error, "(default: the policy's)");
  app->add_option("--threads", f->threads, "worker threads (one copy of each controller each)")->capture_default_str();
  app->add_option("--plot-script", f->plot_script, "plotting script (default tools/plot_robustness.py)");
  app->add_flag("--no-plot", f->no_plot, "write only robustness.csv and robustness.json");
  app->add_flag("--torchscript", f->torchscript,
                "run the TorchScript modules even for nlinkrl policy files (slower; for checks)");
  app->callback([f, app, &run] { run = [f, app] { return run_robustness_cmd(*f, *app); }; });
}

}  // namespace nlinkrl::cli
