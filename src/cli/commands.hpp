// Each subcommand registers itself on the root app and, when chosen, leaves its runner in
// `run`; main() parses, then calls it. Errors a user can fix are nlinkrl::UserError.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json_fwd.hpp>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/sensor_actuator.hpp"
#include "nlinkrl/eval/test_error.hpp"

namespace nlinkrl::cli {

using Runner = std::function<int()>;

// `train --help-all` (main() sees it before the flags are made): every flag in --help.
void set_show_all_flags(bool all);
bool show_all_flags();

void add_options(CLI::App& root, Runner& run);
void add_simulate(CLI::App& root, Runner& run);
void add_bench(CLI::App& root, Runner& run);
void add_train(CLI::App& root, Runner& run);
void add_eval(CLI::App& root, Runner& run);
void add_zone(CLI::App& root, Runner& run);
void add_lqr(CLI::App& root, Runner& run);
void add_sweep(CLI::App& root, Runner& run);
void add_animate(CLI::App& root, Runner& run);
void add_export(CLI::App& root, Runner& run);
void add_robustness(CLI::App& root, Runner& run);

// --links, --substeps, --length-scale, --mass-scale, --friction, --friction-law,
// --friction-eps, --integrator, --rho-inf shared by the commands.
void add_model_options(CLI::App& app, ModelOptions& options, bool with_links = true);
// A policy's (or config's) model options with the model flags the user gave on top; then
// reject_ignored_model_flags.
ModelOptions model_options_with_flags(ModelOptions from_policy, const ModelOptions& flags, const CLI::App& app);
// The system a policy file was made for (its metadata's model and task), with the model flags
// on top: what eval, zone and animate run a policy on.
struct PolicySystem {
  ModelOptions model;
  TaskParams task;
  int n_test;  // the policy's recorded tests per evaluation
};
PolicySystem policy_system(const nlohmann::json& meta, const ModelOptions& flags, const CLI::App& app);
// UserError for a model flag the resolved model would not read (--friction-law or
// --friction-eps without friction, --rho-inf without generalized-alpha).
void reject_ignored_model_flags(const ModelOptions& resolved, const CLI::App& app);

// --obs-noise, --obs-quantum, --delay, --actuator-lag (eval, zone, animate).
struct SensorFlags {
  std::string noise;  // one sigma, or 2N+2 comma-separated
  double quantum = 0;
  int delay = 0;
  double lag = 0;
};
void add_sensor_options(CLI::App& app, SensorFlags& flags);
// The sensors and actuator the flags set (off when none is given); one-line UserError for a
// bad value (sigma < 0, a list of the wrong length, delay outside 0..3, tau < 0, non-finite).
SensorActuator sensor_from_flags(const SensorFlags& flags, int state_dim);

// --test-error positions|state|cart-and-last (a bad value is a one-line error at parse time); `default_text`
// ends the help line, e.g. "(default: the policy's)".
CLI::Option* add_test_error_option(CLI::App& app, std::string& value, const std::string& default_text);
// The criterion to evaluate a policy with: --test-error if given, else the one its metadata
// records, else (a file from before the choice existed) the paper's positions, said on stderr.
TestError policy_test_error(const nlohmann::json& meta, const std::string& flag, const CLI::App& app);

// A drawing script: `given` if set, else $ENV_VAR, else tools/NAME beside the binary or in the
// source tree recorded at configure time; "" when none exists.
std::string find_tool_script(const std::string& given, const char* env_var, const char* name);

// What a script run ended with: its exit code and its stdout + stderr together.
struct ScriptResult {
  int exit_code = 0;
  std::string output;
  // The one line that says why it failed: its last line, without "NAME: error: ".
  std::string error_line(const std::string& script) const;
};
// Runs /usr/bin/python3 SCRIPT ARGS... without a shell (arguments are passed as they are);
// UserError when Python is missing or cannot be started. The script dies with this process:
// SIGINT, SIGTERM or SIGHUP kill its process group and remove `temporaries` before this
// process ends by the same signal; a SIGKILL of this process kills it (PR_SET_PDEATHSIG).
ScriptResult run_python_script(const std::string& script, const std::vector<std::string>& args,
                               const std::vector<std::string>& temporaries = {});

}  // namespace nlinkrl::cli
