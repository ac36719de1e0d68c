// nlinkrl train: PPO (+ curriculum) until the evaluation passes or the budget is spent.
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "commands.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/train/trainer.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/same_file.hpp"

namespace nlinkrl::cli {
namespace {

struct TrainFlags {
  ModelOptions model;  // only the flags given are applied over the config
  int links = 1;
  std::uint64_t seed = 0;
  std::string out, action, config_file, preset, resume, test_error, time_limit;
  std::string normalize_obs, normalize_reward, eval_trigger, confirm_hard_starts;
  int eval_every = 1, confirm_sets = 0;
  long max_steps = 0;
  int copies = 1, threads = 1, attempts = 1;
  double train_x_init = 0, hard_starts = 0, confirm_x_init = 0;
  CurriculumConfig cl;
  bool quiet = false;
};

// A curriculum flag the resolved curriculum would not read is a mistake to report, not a value
// to drop silently: decay flags with --cl-adaptive (which has no clock), adaptive flags without
// it, --cl-decay-steps beside a schedule (whose stages carry their own), and any of them
// without a curriculum at all.
void reject_ignored_curriculum_flags(const CurriculumConfig& cl, const CLI::Option* decay_steps,
                                     std::initializer_list<const CLI::Option*> decay,
                                     std::initializer_list<const CLI::Option*> adaptive,
                                     std::initializer_list<const CLI::Option*> either) {
  const auto first_given = [](std::initializer_list<const CLI::Option*> opts) -> const CLI::Option* {
    for (const auto* o : opts)
      if (o->count() > 0) return o;
    return nullptr;
  };
  const bool none = cl.values.empty() && cl.schedule.empty();
  for (const auto list : {{decay_steps}, decay, adaptive, either})
    if (const auto* o = first_given(list); o != nullptr && none && !cl.adaptive)
      throw UserError(fmt::format("{} needs a curriculum (--cl-values or --cl-schedule)", o->get_name()));
  if (const auto* o = decay_steps->count() > 0 ? decay_steps : first_given(decay); o != nullptr && cl.adaptive)
    throw UserError(fmt::format("{} does not apply to --cl-adaptive, which has no decay steps or decay function",
                                o->get_name()));
  if (const auto* o = first_given(adaptive); o != nullptr && !cl.adaptive)
    throw UserError(fmt::format("{} applies only with --cl-adaptive", o->get_name()));
  if (decay_steps->count() > 0 && !cl.schedule.empty())
    throw UserError(fmt::format("{} does not apply to --cl-schedule, whose stages give their own (VALUES@T)",
                                decay_steps->get_name()));
}

// A resumed run is the run its config.toml describes: a flag that would change it (or write it
// elsewhere) is refused, never silently dropped. Only the budget may grow (--max-steps: the
// same run, continued further, and config.toml records it).
TrainConfig resumed_config(const TrainFlags& f, const CLI::App& app) {
  for (const CLI::Option* o : app.get_options())
    if (o->count() > 0 && o->get_name() != "--resume" && o->get_name() != "--quiet" &&
        o->get_name() != "--threads" && o->get_name() != "--max-steps")
      throw UserError(fmt::format("{} cannot be given with --resume: the run continues as its config.toml "
                                  "says (only --max-steps, --threads and --quiet may be added)",
                                  o->get_name()));
  const std::string file = f.resume + "/config.toml";
  if (!std::filesystem::exists(file)) throw UserError(fmt::format("'{}' has no config.toml", f.resume));
  TrainConfig c = TrainConfig::from_toml_file(file);
  // A run started before the choice existed was judged on the full state; it goes on so.
  if (!toml::parse_file(file).at_path("eval.test_error")) {
    c.eval.test_error = test_error_name(TestError::kState);
    fmt::print(stderr, "nlinkrl: note: {} has no eval.test_error (written before the choice); the run "
                       "continues with 'state', its criterion so far\n", file);
  }
  return c;
}

// The flags the user gave, over the config (each only if given).
void apply_flags(TrainConfig& c, const TrainFlags& f, const CLI::App& app) {
  const auto given = [&app](const char* name) { return app.count(name) > 0; };
  if (given("--seed")) c.seed = f.seed;
  if (given("--action")) c.action = f.action;
  if (given("--max-steps")) c.max_steps = f.max_steps;
  if (given("--copies")) c.copies = f.copies;
  if (given("--attempts")) c.attempts = f.attempts;
  if (given("--hard-starts")) c.hard_starts = f.hard_starts;
  if (given("--train-x-init")) c.train_x_init = f.train_x_init;
  if (given("--test-error")) c.eval.test_error = f.test_error;
  c.model = model_options_with_flags(c.model, f.model, app);
  if (given("--time-limit")) c.task.time_limit = f.time_limit == "on";
  if (given("--normalize-obs")) c.ppo.normalize_obs = f.normalize_obs == "on";
  if (given("--normalize-reward")) c.ppo.normalize_reward = f.normalize_reward == "on";
  if (given("--eval-trigger")) c.eval.trigger = f.eval_trigger;
  if (given("--eval-every")) c.eval.trigger_every = f.eval_every;
  if (given("--confirm-sets")) c.eval.confirm_sets = f.confirm_sets;
  if (given("--confirm-x-init")) c.eval.confirm_x_init = f.confirm_x_init;
  if (given("--confirm-hard-starts")) c.eval.confirm_hard_starts = f.confirm_hard_starts == "on";
  CurriculumConfig& cl = c.curriculum;
  if (given("--cl-values")) cl.values = f.cl.values;
  if (given("--cl-schedule")) cl.schedule = f.cl.schedule;
  if (given("--cl-decay-steps")) cl.decay_steps = f.cl.decay_steps;
  if (given("--cl-function")) cl.function = f.cl.function;
  if (given("--cl-factor")) cl.factor = f.cl.factor;
  if (given("--cl-damping")) cl.damping = f.cl.damping;
  if (given("--cl-adaptive")) cl.adaptive = true;
  if (given("--cl-min-step")) cl.adaptive_params.min_step = f.cl.adaptive_params.min_step;
  if (given("--cl-max-step")) cl.adaptive_params.max_step = f.cl.adaptive_params.max_step;
  if (given("--cl-floor")) cl.adaptive_params.floor = f.cl.adaptive_params.floor;
  const auto opt = [&app](const char* name) { return app.get_option(name); };
  reject_ignored_curriculum_flags(cl, opt("--cl-decay-steps"), {opt("--cl-function"), opt("--cl-factor")},
                                  {opt("--cl-min-step"), opt("--cl-max-step"), opt("--cl-floor")},
                                  {opt("--cl-damping"), opt("--cl-adaptive")});
}

int run_train(const TrainFlags& f, const CLI::App& app) {
  use_threads(f.threads);
  TrainConfig c;
  if (!f.resume.empty()) {
    c = resumed_config(f, app);
  } else {
    // The layers in order: preset, config file, then the flags.
    std::vector<std::string> layers;
    if (!f.preset.empty()) layers.push_back(find_preset(f.preset));
    if (!f.config_file.empty()) layers.push_back(f.config_file);
    c = layers.empty() ? TrainConfig::defaults(f.links)
                       : TrainConfig::from_toml_files(layers, app.count("--links") ? f.links : 0);
  }
  apply_flags(c, f, app);
  std::string dir = f.resume.empty() ? f.out : f.resume;
  if (dir.empty()) dir = fmt::format("runs/{}link_seed{}", c.model.links, c.seed);
  refuse_output_overwriting({{"--config", f.config_file}}, {{"--out", dir + "/config.toml"}});
  TrainOptions opt;
  opt.quiet = f.quiet;
  train(c, dir, !f.resume.empty(), opt);
  return 0;
}

}  // namespace

void add_train(CLI::App& root, Runner& run) {
  auto f = std::make_shared<TrainFlags>();
  auto* app = root.add_subcommand("train", "train a PPO controller (paper 2.2-2.5); writes a run directory");
  app->add_option("--links", f->links, "number of pendulum links N")->capture_default_str();
  app->add_option("--seed", f->seed, "seed of initial states, network init and sampling")->capture_default_str();
  app->add_option("--out", f->out, "run directory (default runs/<links>link_seed<S>)");
  app->add_option("--action", f->action, "continuous | discrete (default continuous)")
      ->check(CLI::IsMember({"continuous", "discrete"}));
  app->add_option("--max-steps", f->max_steps, "training budget in timesteps (default n_learn)");
  app->add_option("--copies", f->copies, "environment copies stepped together (default 1)");
  app->add_option("--attempts", f->attempts,
                  "trainings from fresh seeds until one passes, each with the whole budget, in "
                  "<out>/attempt_<a>/ (1: one training, the paper; default)");
  app->add_option("--hard-starts", f->hard_starts,
                  "share of training episodes that start from the initial state of a test that failed an "
                  "evaluation or confirmation set (the last 64; never a final fresh set; default 0)");
  app->add_option("--train-x-init", f->train_x_init,
                  "training episodes start uniform in +-this (0: the task's x_init, as the tests; default)");
  add_test_error_option(*app, f->test_error, "(default: the config's, else positions)");
  app->add_option("--preset", f->preset, "presets/NAME.toml under the config file and flags (paper: the default; robust; robust_round2; robust_round3; robust_2link; robust_2link_round1; robust_4link; robust_4link_round1)");
  app->add_option("--config", f->config_file, "TOML file with any value of DESIGN's tables (over --preset; flags override it)")
      ->check(CLI::ExistingFile);
  app->add_option("--normalize-obs", f->normalize_obs,
                  "on: observations normalised by running statistics (SB3 VecNormalize; part of "
                  "policy.pt); off: raw states (default)")
      ->check(CLI::IsMember({"on", "off"}));
  app->add_option("--normalize-reward", f->normalize_reward,
                  "on: PPO learns from rewards scaled by the running std of the discounted "
                  "return (SB3 norm_reward); off (default)")
      ->check(CLI::IsMember({"on", "off"}));
  app->add_option("--eval-trigger", f->eval_trigger,
                  "gate: evaluate when reward > lambda_r and loss < lambda_l (paper, default); "
                  "every: when reward > lambda_r, every --eval-every rollouts")
      ->check(CLI::IsMember({"gate", "every"}));
  app->add_option("--eval-every", f->eval_every, "rollouts between evaluations of --eval-trigger every (1)");
  app->add_option("--confirm-sets", f->confirm_sets,
                  "a passed evaluation stops the run only if it also passes this many sets of fresh "
                  "initial states (0: the paper, default)");
  app->add_option("--confirm-x-init", f->confirm_x_init,
                  "the confirmation sets' initial states are uniform in +-this (0: the task's x_init, default)");
  app->add_option("--confirm-hard-starts", f->confirm_hard_starts,
                  "on: a passed evaluation stops the run only if it also passes every state of the "
                  "--hard-starts pool; off (default)")
      ->check(CLI::IsMember({"on", "off"}));
  app->add_option("--resume", f->resume, "continue the run in this directory from its last checkpoint")
      ->check(CLI::ExistingDirectory);
  add_model_options(*app, f->model, false);
  app->add_option("--time-limit", f->time_limit,
                  "on: episodes are truncated at max_episode_steps (default); "
                  "off: only the thresholds end them")
      ->check(CLI::IsMember({"on", "off"}));
  app->add_option("--cl-values", f->cl.values, "curriculum control values c_cart,c_1..c_N (decay to 0)");
  app->add_option("--cl-schedule", f->cl.schedule, "curriculum stages, e.g. \"1,8@5000;0.5,4@9000\"");
  app->add_option("--cl-decay-steps", f->cl.decay_steps, "timestep at which --cl-values reach 0");
  app->add_option("--cl-function", f->cl.function, "decay function")
      ->capture_default_str()
      ->check(CLI::IsMember({"linear", "exponential", "quadratic", "sqrt", "discrete"}));
  app->add_option("--cl-factor", f->cl.factor, "decay factor of the exponential function")
      ->capture_default_str();
  app->add_option("--cl-damping", f->cl.damping, "damping ratio zeta [s]: d = zeta * k")
      ->capture_default_str();
  app->add_flag("--cl-adaptive", f->cl.adaptive, "withdraw assistance on performance (docs/curriculum.md)");
  app->add_option("--cl-min-step", f->cl.adaptive_params.min_step,
                  "adaptive: fraction of the help left withdrawn per rollout at score 0")
      ->capture_default_str();
  app->add_option("--cl-max-step", f->cl.adaptive_params.max_step,
                  "adaptive: ... at score 1")->capture_default_str();
  app->add_option("--cl-floor", f->cl.adaptive_params.floor,
                  "adaptive: level below which the help ends for good")
      ->capture_default_str();
  app->add_option("--threads", f->threads, "LibTorch/OpenBLAS threads (1 keeps runs deterministic)")->capture_default_str();
  app->add_flag("--quiet", f->quiet, "no progress lines");

  app->callback([f, app, &run] { run = [f, app] { return run_train(*f, *app); }; });
}

}  // namespace nlinkrl::cli
