// Each subcommand registers itself on the root app and, when chosen, leaves its runner in
// `run`; main() parses, then calls it. Errors a user can fix are nlinkrl::UserError.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

#include "nlinkrl/env/pendulum_model.hpp"

namespace nlinkrl::cli {

using Runner = std::function<int()>;

void add_simulate(CLI::App& root, Runner& run);
void add_bench(CLI::App& root, Runner& run);
void add_train(CLI::App& root, Runner& run);
void add_eval(CLI::App& root, Runner& run);
void add_zone(CLI::App& root, Runner& run);
void add_lqr(CLI::App& root, Runner& run);
void add_sweep(CLI::App& root, Runner& run);

// --links, --substeps, --length-scale, --mass-scale, --friction, --friction-law,
// --friction-eps, --integrator, --rho-inf shared by the commands.
void add_model_options(CLI::App& app, ModelOptions& options, bool with_links = true);
// A policy's (or config's) model options with the model flags the user gave on top; then
// reject_ignored_model_flags.
ModelOptions model_options_with_flags(ModelOptions from_policy, const ModelOptions& flags, const CLI::App& app);
// UserError for a model flag the resolved model would not read (--friction-law or
// --friction-eps without friction, --rho-inf without generalized-alpha).
void reject_ignored_model_flags(const ModelOptions& resolved, const CLI::App& app);

}  // namespace nlinkrl::cli
