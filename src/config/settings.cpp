#include "nlinkrl/config/settings.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include <fmt/format.h>

#include "nlinkrl/curriculum/decay.hpp"
#include "nlinkrl/env/model_fields.hpp"
#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/util/activation.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

const char* group_name(SettingGroup g) {
  switch (g) {
    case SettingGroup::kPpo: return "PPO";
    case SettingGroup::kEval: return "Evaluation";
    case SettingGroup::kCurriculum: return "Curriculum";
    case SettingGroup::kModel: return "Model";
    case SettingGroup::kTask: return "Task";
    default: return "Run";
  }
}

namespace {

// The allowed names of a setting kept as text: the enum's one name table (util/choice.hpp).
template <class E>
std::vector<std::string> names_of() {
  const auto& names = ChoiceNames<E>::names;
  return std::vector<std::string>(names.begin(), names.end());
}

// Help lines of the model's and the task's values, which env/model_fields.hpp lists (the
// list policy files are read and written by) and PendulumModel checks.
struct Described {
  const char* key;
  const char* help;
  const char* flag;
};

const Described kModelHelp[] = {
    {"links", "number of pendulum links N (train: --links, which also selects the task's values)", ""},
    {"cart_mass", "cart mass [kg]", ""},
    {"link_mass", "mass of each link [kg]", ""},
    {"link_length", "length of each link [m]", ""},
    {"gravity", "gravitational acceleration [m/s^2]", ""},
    {"length_scale", "scale of every link length (a modified system, paper 3.2)", "--length-scale"},
    {"mass_scale", "scale of every link mass (a modified system, paper 3.2)", "--mass-scale"},
    {"friction", "Coulomb joint friction f_rel: torque f_rel m g L", "--friction"},
    {"friction_eps", "friction regularisation velocity eps [rad/s], > 0", "--friction-eps"},
    {"friction_law", "friction's sign(w) near 0: tanh (tanh(w/eps)) or linear (w/eps within +-eps, Exudyn's)",
     "--friction-law"},
    {"substeps", "integrator steps per 0.02 s step (0: RK4 1/3/6 for 1/2/3 links, generalized-alpha 1)",
     "--substeps"},
    {"integrator", "rk4, or generalized-alpha (implicit, restarted every 0.02 s step as in Exudyn)", "--integrator"},
    {"rho_inf", "generalized-alpha spectral radius at infinite frequency, in [0, 1]", "--rho-inf"},
    {"link_inertia",
     "each link's inertia about its joint as a factor of m L^2, in [0.25, 1] (0.5: the paper's; 1/3: a thin rod's)",
     "--link-inertia"},
};

const Described kTaskHelp[] = {
    {"force_max", "f_cart [N]: forces are limited to +-f_cart", ""},
    {"chi_x", "chi_x [m]: the cart's and the tip's termination bound and reward scale", ""},
    {"chi_phi", "chi_phi [rad]: the angles' termination bound and reward scale", ""},
    {"max_test_error", "chi_test: a test passes when its error stays below it", ""},
    {"w_p", "the reward's position weight, in [0, 1]", ""},
    {"max_episode_steps", "training episode length [steps] (also the rollout length unless ppo.n_steps)", ""},
    {"x_init", "training and test initial states uniform in +-x_init", ""},
    {"time_limit", "on: episodes are truncated at max_episode_steps; off: only the thresholds end them",
     "--time-limit"},
};

template <class Table>
const Described& described(const Table& table, const char* key) {
  for (const auto& d : table)
    if (std::string_view(d.key) == key) return d;
  throw std::logic_error(std::string("settings: no help line for ") + key);
}

std::string number_text(double v) {
  if (v >= 1e9 && std::log10(v) == std::floor(std::log10(v))) return fmt::format("10^{}", std::lround(std::log10(v)));
  if (v == std::floor(v) && std::abs(v) < 1e15) return fmt::format("{}", static_cast<long long>(v));
  return fmt::format("{:g}", v);
}

bool integral(const Setting& s) {
  return std::holds_alternative<int*>(s.ptr) || std::holds_alternative<long*>(s.ptr) ||
         std::holds_alternative<std::uint64_t*>(s.ptr);
}

// The whole token, a decimal integer that T can hold.
template <class T>
T parse_integer(const std::string& text, const std::string& what) {
  T v{};
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, v);
  if (text.empty() || r.ec != std::errc() || r.ptr != end)
    throw UserError(fmt::format("{}: '{}' is not a whole number in {}..{}", what, text,
                                std::numeric_limits<T>::min(), std::numeric_limits<T>::max()));
  return v;
}

double parse_number(const std::string& text, const std::string& what) {
  errno = 0;
  char* end = nullptr;
  const double v = text.empty() || std::isspace(static_cast<unsigned char>(text[0])) ? 0 : std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE)
    throw UserError(fmt::format("{}: '{}' is not a number", what, text));
  return v;
}


// "a, b or c"
std::string alternatives_of(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i)
    out += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  return out;
}

}  // namespace

std::string Setting::range_text() const {
  if (const auto* c = std::get_if<ChoiceRef>(&ptr)) return "one of " + c->alternatives();
  if (!choices.empty()) return "one of " + alternatives_of(choices);
  std::string text;
  const bool finite_lo = std::isfinite(lo), finite_hi = std::isfinite(hi);
  if (finite_lo && finite_hi) {
    if (integral(*this) || (!lo_open && !hi_open)) text = fmt::format("in {}..{}", number_text(lo), number_text(hi));
    else text = fmt::format("in {}{}, {}{}", lo_open ? "(" : "[", number_text(lo), number_text(hi), hi_open ? ")" : "]");
  } else if (finite_lo) {
    text = fmt::format("{} {}", lo_open ? ">" : ">=", number_text(lo));
  } else if (finite_hi) {
    text = fmt::format("{} {}", hi_open ? "<" : "<=", number_text(hi));
  }
  if (*note) text += fmt::format(" ({})", note);
  return text;
}

std::string Setting::type_name() const {
  return std::visit(
      [](auto* p) -> std::string {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, double>) return "number";
        else if constexpr (std::is_same_v<T, bool>) return "boolean";
        else if constexpr (std::is_same_v<T, std::string>) return "text";
        else return "integer";
      },
      std::visit([](auto& v) -> std::variant<double*, int*, bool*, std::string*> {
        using V = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<V, ChoiceRef>) return static_cast<std::string*>(nullptr);
        else if constexpr (std::is_same_v<V, double*> || std::is_same_v<V, bool*> || std::is_same_v<V, std::string*>) return v;
        else return static_cast<int*>(nullptr);
      }, ptr));
}

std::vector<Setting> settings(TrainConfig& c) {
  using G = SettingGroup;
  std::vector<Setting> out;
  const auto add = [&out](const char* section, const char* key, SettingPtr p, const char* help, G group) -> Setting& {
    Setting s{};
    s.section = section;
    s.key = key;
    s.ptr = p;
    s.help = help;
    s.group = group;
    out.push_back(std::move(s));
    return out.back();
  };
  // Run: what is trained, how long, how many copies.
  add("run", "action", choice_ref(c.action), "action space: a Gaussian force, or the two forces +-f_cart", G::kRun)
      .with_flag("--action", true);
  add("run", "seed", &c.seed, "seed of initial states, network initialisation and sampling", G::kRun)
      .with_flag("--seed", true);
  // Its lower end is the rollout (TrainConfig::validate, the last rule: tools/tune.py checks a
  // space with --max-steps -1 and reads that rule's refusal as "everything else is valid").
  add("run", "max_steps", &c.max_steps, "training budget [timesteps]", G::kRun)
      .in(0, 1e12).with_note("0: task.n_learn; else at least one rollout").with_flag("--max-steps", true);
  out.back().lo = -std::numeric_limits<double>::infinity();
  add("run", "copies", &c.copies, "environment copies stepped together", G::kRun).in(1, 1024).with_flag("--copies");
  add("run", "train_x_init", &c.train_x_init,
      "training episodes start uniform in +-this; tests keep task.x_init", G::kRun)
      .in(0, 10).with_note("0: the task's x_init").with_flag("--train-x-init");
  add("run", "hard_starts", &c.hard_starts,
      "share of training episodes that start where a test of an evaluation or confirmation set failed (the last 64)",
      G::kRun)
      .in(0, 1).with_flag("--hard-starts");
  add("run", "attempts", &c.attempts,
      "trainings from fresh seeds until one passes, each with the whole budget, in <out>/attempt_<a>/", G::kRun)
      .in(1, 100).with_flag("--attempts");
  add("run", "attempt_patience", &c.attempt_patience,
      "a training that has failed this many evaluations stops (with run.attempts, the next one starts)", G::kRun)
      .in(0, 1000000).with_note("0: never, it spends the budget").with_flag("--attempt-patience");
  add("run", "checkpoint_every", &c.checkpoint_every, "rollouts between checkpoints", G::kRun).at_least(1);
  add("run", "keep_checkpoints", &c.keep_checkpoints, "checkpoints kept (the newest)", G::kRun).at_least(1);

  // PPO (paper Table 2, otherwise Stable-Baselines3's defaults).
  PpoConfig& p = c.ppo;
  add("ppo", "learning_rate", &p.learning_rate, "Adam's learning rate", G::kPpo)
      .in(0, 1).open_lo().with_flag("--learning-rate", true);
  add("ppo", "lr_schedule", choice_ref(p.lr_schedule), "learning rate: constant, or linear to 0 at the budget",
      G::kPpo).with_flag("--lr-schedule");
  add("ppo", "n_steps", &p.n_steps, "rollout length per copy", G::kPpo)
      .in(0, 1000000).with_note("0: max_episode_steps").with_flag("--n-steps");
  add("ppo", "batch_size", &p.batch_size, "minibatch size", G::kPpo).in(2, 10000000).with_flag("--batch-size");
  add("ppo", "n_epochs", &p.n_epochs, "passes over each rollout", G::kPpo).in(1, 10000).with_flag("--n-epochs");
  add("ppo", "gamma", &p.gamma, "discount factor", G::kPpo).in(0, 1).open_lo().with_flag("--gamma");
  add("ppo", "gae_lambda", &p.gae_lambda, "GAE lambda", G::kPpo).in(0, 1).with_flag("--gae-lambda");
  add("ppo", "clip_range", &p.clip_range, "epsilon of the clipped surrogate", G::kPpo)
      .in(0, 1).open_lo().open_hi().with_flag("--clip-range");
  add("ppo", "clip_schedule", choice_ref(p.clip_schedule), "clip range: constant, or linear to 0 at the budget",
      G::kPpo).with_flag("--clip-schedule");
  add("ppo", "ent_coef", &p.ent_coef, "entropy coefficient", G::kPpo).in(0, 1000).with_flag("--ent-coef");
  add("ppo", "vf_coef", &p.vf_coef, "value-loss coefficient", G::kPpo).in(0, 1000).with_flag("--vf-coef");
  add("ppo", "max_grad_norm", &p.max_grad_norm, "gradient-norm clip", G::kPpo).in(0, 1e6).open_lo()
      .with_flag("--max-grad-norm");
  add("ppo", "adam_eps", &p.adam_eps, "Adam's epsilon", G::kPpo).in(0, 1).open_lo();
  add("ppo", "log_std_init", &p.log_std_init,
      "initial log standard deviation of the policy, in units of f_cart (0: sigma = f_cart)", G::kPpo)
      .in(-20, 5).with_flag("--log-std-init");
  add("ppo", "hidden", &p.hidden, "width of the hidden layers, actor and critic", G::kPpo).in(1, 4096)
      .with_flag("--hidden");
  add("ppo", "actor_layers", &p.actor_layers, "hidden layers of the actor", G::kPpo).in(1, 8);
  add("ppo", "actor_hidden", &p.actor_hidden, "their width", G::kPpo).in(0, 4096).with_note("0: hidden");
  add("ppo", "critic_layers", &p.critic_layers, "hidden layers of the critic", G::kPpo).in(1, 8);
  add("ppo", "critic_hidden", &p.critic_hidden, "their width", G::kPpo).in(0, 4096).with_note("0: hidden");
  add("ppo", "activation", &p.activation, "activation of the hidden layers: tanh (the paper's) or relu", G::kPpo)
      .one_of(names_of<Activation>());
  add("ppo", "normalize_advantage", &p.normalize_advantage, "advantages normalised per minibatch", G::kPpo);
  add("ppo", "backend", choice_ref(p.backend), "gradients: analytic (eigen, fast) or LibTorch autograd (torch)",
      G::kPpo).with_flag("--backend");
  add("ppo", "normalize_obs", &p.normalize_obs,
      "observations normalised by running statistics (SB3 VecNormalize; folded into policy.pt)", G::kPpo)
      .with_flag("--normalize-obs");
  add("ppo", "normalize_reward", &p.normalize_reward,
      "PPO learns from rewards scaled by the running std of the discounted return (SB3 norm_reward)", G::kPpo)
      .with_flag("--normalize-reward");

  // Evaluation (paper 2.3) and when it runs.
  EvalConfig& e = c.eval;
  add("eval", "trigger", choice_ref(e.trigger),
      "when to evaluate: gate (mean reward > lambda_r and loss < lambda_l, the paper's text), every (mean reward "
      "> lambda_r), last-step (the last step's reward > lambda_r, the authors' code)",
      G::kEval).with_flag("--eval-trigger", true);
  add("eval", "reward_threshold", &e.reward_threshold, "lambda_r", G::kEval).in(-1e300, 1)
      .with_flag("--reward-threshold");
  out.back().lo = -std::numeric_limits<double>::infinity();
  add("eval", "loss_threshold", &e.loss_threshold, "lambda_l (gate only)", G::kEval).above(0)
      .with_flag("--loss-threshold");
  add("eval", "trigger_every", &e.trigger_every, "rollouts at least between evaluations of trigger every", G::kEval)
      .in(1, 1000000).with_flag("--eval-every");
  add("eval", "min_steps_between", &e.min_steps_between,
      "training steps at least between evaluations of trigger last-step", G::kEval)
      .in(0, 1e12).with_flag("--eval-min-steps");
  add("eval", "after_update", &e.after_update,
      "evaluate the policy after the rollout's update (the authors' code) rather than before it", G::kEval)
      .with_flag("--eval-after-update");
  add("eval", "test_error", choice_ref(e.test_error),
      "test error over the positions (the paper's), the full state, or the cart and the last link (the authors' "
      "code)",
      G::kEval).with_flag("--test-error", true);
  add("eval", "n_eval", &e.n_eval, "steps per test (5000 = 100 s)", G::kEval).in(4, 10000000).with_flag("--n-eval");
  add("eval", "required", &e.required, "tests that must pass", G::kEval)
      .in(0, 1000000).with_note("0: all n_test");
  add("eval", "blowup", &e.blowup, "a test whose ||[q, qdot]||_inf exceeds this fails at once", G::kEval).above(0);
  add("eval", "reeval_sets", &e.reeval_sets, "fresh test sets the final policy is judged on", G::kEval)
      .in(0, 1000).with_flag("--reeval-sets");
  add("eval", "confirm_sets", &e.confirm_sets,
      "a passed evaluation stops the run only if it also passes this many fresh sets", G::kEval)
      .in(0, 100).with_flag("--confirm-sets");
  add("eval", "confirm_x_init", &e.confirm_x_init, "the confirmation sets start uniform in +-this", G::kEval)
      .in(0, 10).with_note("0: the task's x_init").with_flag("--confirm-x-init");
  add("eval", "confirm_hard_starts", &e.confirm_hard_starts,
      "a pass must also hold on every state of the run.hard_starts pool", G::kEval)
      .with_flag("--confirm-hard-starts");

  // Curriculum (paper 2.5, 4).
  CurriculumConfig& cl = c.curriculum;
  add("curriculum", "values", &cl.values, "control values c_cart,c_1..c_N that decay to 0, e.g. 1,0.8",
      G::kCurriculum).with_flag("--cl-values", true);
  add("curriculum", "decay_steps", &cl.decay_steps, "timestep at which the values reach 0", G::kCurriculum)
      .at_least(0).with_flag("--cl-decay-steps", true);
  add("curriculum", "schedule", &cl.schedule, "several stages, e.g. \"1,8@5000;0.5,4@9000\"", G::kCurriculum)
      .with_flag("--cl-schedule");
  add("curriculum", "function", &cl.function, "decay function", G::kCurriculum)
      .with_flag("--cl-function").one_of(names_of<DecayFunction>());
  add("curriculum", "factor", &cl.factor, "decay factor of the exponential function", G::kCurriculum)
      .in(0, 1).open_lo().with_flag("--cl-factor");
  add("curriculum", "damping", &cl.damping, "damping ratio zeta [s]: d = zeta k", G::kCurriculum)
      .at_least(0).with_flag("--cl-damping");
  add("curriculum", "adaptive", &cl.adaptive, "withdraw the assistance on performance, not on a clock",
      G::kCurriculum).with_flag("--cl-adaptive").as_switch();
  add("curriculum", "adaptive_min_step", &cl.adaptive_params.min_step,
      "adaptive: fraction of the help left withdrawn per rollout at score 0", G::kCurriculum)
      .with_flag("--cl-min-step");
  add("curriculum", "adaptive_max_step", &cl.adaptive_params.max_step, "adaptive: ... at score 1", G::kCurriculum)
      .with_flag("--cl-max-step");
  add("curriculum", "adaptive_floor", &cl.adaptive_params.floor,
      "adaptive: level below which the help ends for good", G::kCurriculum).with_flag("--cl-floor");

  // The model and the task (DESIGN's task table; PendulumModel checks their values).
  visit_model_fields(c.model, [&](const char* key, auto& v, bool in_config, bool) {
    if (!in_config) return;
    const Described& d = described(kModelHelp, key);
    Setting& s = add("model", key, &v, d.help, G::kModel).with_flag(d.flag, std::string_view(key) == "friction");
    if (std::string_view(key) == "friction_law") s.one_of(names_of<FrictionLaw>());
    if (std::string_view(key) == "integrator") s.one_of(names_of<Integrator>());
  });
  visit_task_fields(c.task, [&](const char* key, auto& v, bool in_config, bool) {
    if (!in_config) return;
    const Described& d = described(kTaskHelp, key);
    add("task", key, &v, d.help, G::kTask).with_flag(d.flag);
  });
  add("task", "n_learn", &c.n_learn, "the task's training budget [timesteps] (run.max_steps overrides it)", G::kTask)
      .in(1, 1e12);
  add("task", "n_test", &c.eval.n_test, "tests per evaluation", G::kTask).in(1, 1000000);
  return out;
}

void set_from_text(const Setting& s, const std::string& text, const std::string& what) {
  std::visit(
      [&](auto p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, ChoiceRef>) {
          p.set(p.target, text, what);
        } else if constexpr (std::is_same_v<T, double*>) {
          *p = parse_number(text, what);
        } else if constexpr (std::is_same_v<T, bool*>) {
          if (text == "true" || text == "on") *p = true;
          else if (text == "false" || text == "off") *p = false;
          else throw UserError(fmt::format("{}: '{}' is not on, off, true or false", what, text));
        } else if constexpr (std::is_same_v<T, std::string*>) {
          if (!s.choices.empty() && std::find(s.choices.begin(), s.choices.end(), text) == s.choices.end())
            throw UserError(fmt::format("{} must be {}, got '{}'", what, alternatives_of(s.choices), text));
          *p = text;
        } else {
          *p = parse_integer<std::remove_pointer_t<T>>(text, what);
        }
      },
      s.ptr);
}

std::string value_text(const Setting& s) {
  return std::visit(
      [](auto p) -> std::string {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, ChoiceRef>) return p.get(p.target);
        else if constexpr (std::is_same_v<T, bool*>) return *p ? "true" : "false";
        else if constexpr (std::is_same_v<T, std::string*>) return p->empty() ? "none" : "\"" + *p + "\"";
        else return fmt::format("{}", *p);
      },
      s.ptr);
}

void check_range(const Setting& s) {
  if (const auto* text = std::get_if<std::string*>(&s.ptr); text && !s.choices.empty() &&
      std::find(s.choices.begin(), s.choices.end(), **text) == s.choices.end())
    throw UserError(fmt::format("{} must be {}, got '{}'", s.name(), alternatives_of(s.choices), **text));
  if (!s.bounded) return;
  const double v = std::visit(
      [](auto p) -> double {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, double*> || std::is_same_v<T, int*> || std::is_same_v<T, long*> ||
                      std::is_same_v<T, std::uint64_t*>)
          return static_cast<double>(*p);
        else return 0.0;
      },
      s.ptr);
  const bool ok = std::isfinite(v) && (s.lo_open ? v > s.lo : v >= s.lo) && (s.hi_open ? v < s.hi : v <= s.hi);
  if (!ok) throw UserError(fmt::format("{} must be {}, got {}", s.name(), s.range_text(), value_text(s)));
}

std::string settings_reference_markdown() {
  TrainConfig c = TrainConfig::defaults(1);
  std::ostringstream md;
  md << "# Training settings\n\n"
        "Every value a training reads, from `nlinkrl options` (a test keeps this file equal to it).\n"
        "Set them in a TOML file (`[section] key = value`, for `train --config` or a preset), with a flag of\n"
        "`nlinkrl train`, or with `--set section.key=value`. Layers, later wins: the defaults for `--links`,\n"
        "the preset, `--config`, the flags, `--set`. Defaults are for 1 link; `[task]` values follow the\n"
        "number of links (docs/design.md, the task table).\n";
  SettingGroup current = SettingGroup::kTask;
  bool first = true;
  for (const Setting& s : settings(c)) {
    if (first || s.group != current) {
      md << "\n## " << group_name(s.group) << "\n\n| key | default | range | flag | what it is |\n|---|---|---|---|---|\n";
      current = s.group;
      first = false;
    }
    std::string help = s.help;
    for (auto pos = help.find('|'); pos != std::string::npos; pos = help.find('|', pos + 2)) help.replace(pos, 1, "\\|");
    md << "| `" << s.name() << "` | `" << value_text(s) << "` | " << s.range_text() << " | "
       << (*s.flag ? fmt::format("`{}`", s.flag) : std::string()) << " | " << help << " |\n";
  }
  return md.str();
}

}  // namespace nlinkrl
