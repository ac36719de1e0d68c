// nlinkrl lqr: the discrete-time LQR reference controller of the Eigen model, exported in the
// policy-file format (TorchScript + meta.json), so `eval` and `zone` take it unchanged.
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/eval/lqr.hpp"
#include "nlinkrl/io/lqr_policy.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/same_file.hpp"

namespace nlinkrl::cli {
namespace {

struct LqrFlags {
  ModelOptions model;
  LqrWeights weights;
  std::string out = "lqr.pt", test_error = test_error_name(TestError::kPositions), config_file;
  bool check = false;
};

int run_lqr(const LqrFlags& f, const CLI::App& app) {
  use_threads(1);
  if (f.model.links < 1) throw UserError(fmt::format("--links must be >= 1, got {}", f.model.links));
  refuse_output_overwriting({{"--config", f.config_file}}, {{"--out", f.out}});
  // A config file gives the model and the task row (e.g. a 4-link row with another force), so
  // the reference controller is designed and clamped for the task a training uses.
  ModelOptions options = f.model;
  std::optional<TaskParams> task;
  if (!f.config_file.empty()) {
    const TrainConfig c = TrainConfig::from_toml_file(f.config_file, app.count("--links") ? f.model.links : 0);
    options = model_options_with_flags(c.model, f.model, app);
    task = c.task;
  }
  reject_ignored_model_flags(options, app);
  const PendulumModel model = task ? PendulumModel(options, *task) : PendulumModel(options);
  const LqrDesign d = design_lqr(model, f.weights);
  std::string k;
  for (int i = 0; i < d.K.size(); ++i) k += fmt::format("{}{:.6g}", i ? ", " : "", d.K[i]);
  fmt::print("LQR for {}: h = {:g} s, Q = diag({:g} positions, {:g} rates), R = {:g}\n", model.describe(),
             model.dt(), f.weights.q_pos, f.weights.q_vel, f.weights.r);
  fmt::print("  K = [{}]\n  Riccati iterations {}, closed-loop spectral radius {:.6f}\n", k, d.iterations,
             d.spectral_radius);
  if (!(d.spectral_radius < 1)) throw UserError("the LQR closed loop is not stable (spectral radius >= 1)");
  const TestError criterion = parse_test_error(f.test_error, "--test-error");
  nlohmann::json meta = lqr_meta(model, f.weights, d);
  record_test_error(meta, criterion);  // what `eval` and `zone` judge it by, and --check here
  save_policy(f.out, lqr_module(d.K, model.task().force_max), meta);
  fmt::print("  wrote {}\n", f.out);
  if (f.check) {
    // The written file's TorchScript module itself (LibTorch), not the fast path.
    PolicyController pc = make_policy_controller(load_policy(f.out), ForwardPath::kTorchScript);
    Controller& c = *pc.controller;
    EvalProtocol protocol = EvalProtocol::of(model);
    protocol.test_error = criterion;
    const EvalResult r = evaluate(model, c, protocol, 12345);
    fmt::print("  evaluation (seed 12345): passed {}/{}: {}\n", r.passed, r.tests, r.pass ? "PASS" : "FAIL");
  }
  return 0;
}

}  // namespace

void add_lqr(CLI::App& root, Runner& run) {
  auto f = std::make_shared<LqrFlags>();
  auto* app = root.add_subcommand("lqr", "discrete-time LQR reference controller, exported as a policy file");
  add_model_options(*app, f->model, true);
  app->add_option("--out", f->out, "policy file to write")->capture_default_str();
  app->add_option("--q-pos", f->weights.q_pos, "Q weight of x and the angles")->capture_default_str();
  app->add_option("--q-vel", f->weights.q_vel, "Q weight of the rates")->capture_default_str();
  app->add_option("--r", f->weights.r, "R weight of the force")->capture_default_str();
  app->add_option("--config", f->config_file, "TOML file (as train --config) whose [model] and [task] to use; flags override the model")
      ->check(CLI::ExistingFile);
  app->add_flag("--check", f->check, "run the evaluation protocol on the written file");
  add_test_error_option(*app, f->test_error, "(recorded in the file; default positions)");
  app->callback([f, app, &run] { run = [f, app] { return run_lqr(*f, *app); }; });
}

}  // namespace nlinkrl::cli
