#include "nlinkrl/config/train_config.hpp"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <functional>
#include <sstream>
#include <variant>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "nlinkrl/curriculum/decay.hpp"
#include "nlinkrl/env/model_fields.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/read_file.hpp"
#include "nlinkrl/util/toml_integer.hpp"

namespace nlinkrl {
namespace {

using FieldPtr = std::variant<double*, int*, long*, bool*, std::string*, std::uint64_t*>;
struct Field {
  const char* section;
  const char* key;
  FieldPtr ptr;
};

// The single table of every configurable value: loading, writing and the docs follow it.
std::vector<Field> fields(TrainConfig& c) {
  std::vector<Field> out;
  visit_model_fields(c.model, [&](const char* key, auto& v, bool in_config, bool) {
    if (in_config) out.push_back({"model", key, &v});
  });
  visit_task_fields(c.task, [&](const char* key, auto& v, bool in_config, bool) {
    if (in_config) out.push_back({"task", key, &v});
  });
  // The task table's two sizes, kept under [task] as the paper's rows have them.
  out.push_back({"task", "n_learn", &c.n_learn});
  out.push_back({"task", "n_test", &c.eval.n_test});
  std::vector<Field> rest{
      {"ppo", "learning_rate", &c.ppo.learning_rate},
      {"ppo", "lr_schedule", &c.ppo.lr_schedule},
      {"ppo", "n_steps", &c.ppo.n_steps},
      {"ppo", "batch_size", &c.ppo.batch_size},
      {"ppo", "n_epochs", &c.ppo.n_epochs},
      {"ppo", "gamma", &c.ppo.gamma},
      {"ppo", "gae_lambda", &c.ppo.gae_lambda},
      {"ppo", "clip_range", &c.ppo.clip_range},
      {"ppo", "clip_schedule", &c.ppo.clip_schedule},
      {"ppo", "ent_coef", &c.ppo.ent_coef},
      {"ppo", "vf_coef", &c.ppo.vf_coef},
      {"ppo", "max_grad_norm", &c.ppo.max_grad_norm},
      {"ppo", "adam_eps", &c.ppo.adam_eps},
      {"ppo", "log_std_init", &c.ppo.log_std_init},
      {"ppo", "hidden", &c.ppo.hidden},
      {"ppo", "actor_layers", &c.ppo.actor_layers},
      {"ppo", "actor_hidden", &c.ppo.actor_hidden},
      {"ppo", "critic_layers", &c.ppo.critic_layers},
      {"ppo", "critic_hidden", &c.ppo.critic_hidden},
      {"ppo", "activation", &c.ppo.activation},
      {"ppo", "normalize_advantage", &c.ppo.normalize_advantage},
      {"ppo", "backend", &c.ppo.backend},
      {"ppo", "normalize_obs", &c.ppo.normalize_obs},
      {"ppo", "normalize_reward", &c.ppo.normalize_reward},
      {"eval", "reward_threshold", &c.eval.reward_threshold},
      {"eval", "loss_threshold", &c.eval.loss_threshold},
      {"eval", "n_eval", &c.eval.n_eval},
      {"eval", "required", &c.eval.required},
      {"eval", "blowup", &c.eval.blowup},
      {"eval", "test_error", &c.eval.test_error},
      {"eval", "reeval_sets", &c.eval.reeval_sets},
      {"eval", "confirm_sets", &c.eval.confirm_sets},
      {"eval", "confirm_hard_starts", &c.eval.confirm_hard_starts},
      {"eval", "confirm_x_init", &c.eval.confirm_x_init},
      {"eval", "trigger", &c.eval.trigger},
      {"eval", "trigger_every", &c.eval.trigger_every},
      {"curriculum", "values", &c.curriculum.values},
      {"curriculum", "schedule", &c.curriculum.schedule},
      {"curriculum", "decay_steps", &c.curriculum.decay_steps},
      {"curriculum", "function", &c.curriculum.function},
      {"curriculum", "factor", &c.curriculum.factor},
      {"curriculum", "damping", &c.curriculum.damping},
      {"curriculum", "adaptive", &c.curriculum.adaptive},
      {"curriculum", "adaptive_min_step", &c.curriculum.adaptive_params.min_step},
      {"curriculum", "adaptive_max_step", &c.curriculum.adaptive_params.max_step},
      {"curriculum", "adaptive_floor", &c.curriculum.adaptive_params.floor},
      {"run", "action", &c.action},
      {"run", "seed", &c.seed},
      {"run", "max_steps", &c.max_steps},
      {"run", "copies", &c.copies},
      {"run", "train_x_init", &c.train_x_init},
      {"run", "hard_starts", &c.hard_starts},
      {"run", "attempts", &c.attempts},
      {"run", "checkpoint_every", &c.checkpoint_every},
      {"run", "keep_checkpoints", &c.keep_checkpoints},
  };
  out.insert(out.end(), rest.begin(), rest.end());
  return out;
}

std::string where(const std::string& path, const char* section, const char* key) {
  return fmt::format("{}: [{}] {}", path, section, key);
}

// Seeds are 0..2^64-1; TOML integers stop at 2^63-1, so larger seeds are written (and read)
// as a decimal string.
std::uint64_t unsigned64(const toml::node& n, const std::string& at) {
  if (n.is_string()) {
    const std::string t = *n.value<std::string>();
    errno = 0;
    char* end = nullptr;
    const unsigned long long v = t.empty() || t[0] == '-' || t[0] == '+' || t[0] == ' ' ? 0 : std::strtoull(t.c_str(), &end, 10);
    if (t.empty() || end != t.c_str() + t.size() || errno == ERANGE || !std::isdigit(static_cast<unsigned char>(t[0])))
      throw UserError(fmt::format("{} = \"{}\" is not a whole number in 0..18446744073709551615", at, t));
    return v;
  }
  const auto v = toml_integer_as<std::int64_t>(n, at);
  if (v < 0) throw UserError(fmt::format("{} = {} is out of range (0..18446744073709551615)", at, v));
  return static_cast<std::uint64_t>(v);
}

void assign(const Field& f, const toml::node& n, const std::string& path) {
  const std::string at = where(path, f.section, f.key);
  std::visit(
      [&](auto* p) {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, double>) {
          auto v = n.value<double>();
          if (!v || !(n.is_floating_point() || n.is_integer()))
            throw UserError(fmt::format("{} must be a number", at));
          *p = *v;
        } else if constexpr (std::is_same_v<T, bool>) {
          if (!n.is_boolean()) throw UserError(fmt::format("{} must be true or false", at));
          *p = *n.value<bool>();
        } else if constexpr (std::is_same_v<T, std::string>) {
          if (!n.is_string()) throw UserError(fmt::format("{} must be a string", at));
          *p = *n.value<std::string>();
        } else if constexpr (std::is_same_v<T, std::uint64_t>) {
          *p = unsigned64(n, at);
        } else {
          *p = toml_integer_as<T>(n, at);
        }
      },
      f.ptr);
}

void require(bool ok, const std::string& message) {
  if (!ok) throw UserError(message);
}

struct Layer {
  toml::table table;
  std::string path;
};

// The number of links selects the task defaults before the files' own values apply.
TrainConfig from_layers(const std::vector<Layer>& layers, int links_override) {
  int links = 1;
  std::string links_from = layers.empty() ? std::string("defaults") : layers.back().path;
  for (const auto& l : layers)
    if (const auto* n = l.table.at_path("model.links").node()) {
      links = toml_integer_as<int>(*n, where(l.path, "model", "links"));
      links_from = l.path;
    }
  if (links_override > 0) links = links_override;
  if (links < 1) throw UserError(fmt::format("{}: [model] links must be >= 1", links_from));
  TrainConfig c = TrainConfig::defaults(links);
  const auto all = fields(c);
  for (const auto& l : layers) {
    for (const auto& [section, node] : l.table) {
      const auto* sub = node.as_table();
      if (sub == nullptr)
        throw UserError(fmt::format("{}: '{}' is not a section (expected [model], [task], [ppo], "
                                    "[eval], [curriculum] or [run])", l.path, section.str()));
      for (const auto& [key, value] : *sub) {
        const Field* match = nullptr;
        for (const auto& f : all)
          if (section.str() == f.section && key.str() == f.key) match = &f;
        if (match == nullptr)
          throw UserError(fmt::format("{}: unknown key [{}] {}", l.path, section.str(), key.str()));
        assign(*match, value, l.path);
      }
    }
  }
  c.model.links = links;
  c.validate();
  return c;
}

toml::table parse_toml_file(const std::string& path) {
  const std::string text = read_file(path);  // a regular file within the cap (/dev/zero is not)
  try {
    return toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    const auto& src = e.source();
    throw UserError(fmt::format("{}:{}:{}: {}", path, src.begin.line, src.begin.column,
                                std::string(e.description())));
  }
}
}  // namespace

TrainConfig TrainConfig::defaults(int links) {
  TrainConfig c;
  c.model.links = links;
  c.task = PendulumModel::default_task(links);
  c.n_learn = default_n_learn(links);
  c.eval.n_test = EvalProtocol::default_n_test(links);
  return c;
}

long TrainConfig::default_n_learn(int links) { return links == 1 ? 80000 : links == 2 ? 150000 : 350000; }

TaskParams TrainConfig::training_task() const {
  TaskParams t = task;
  if (train_x_init > 0) t.x_init = train_x_init;
  return t;
}

TrainConfig TrainConfig::from_toml_file(const std::string& path, int links_override) {
  return from_toml_files({path}, links_override);
}

TrainConfig TrainConfig::from_toml_files(const std::vector<std::string>& paths, int links_override) {
  std::vector<Layer> layers;
  for (const auto& p : paths) layers.push_back({parse_toml_file(p), p});
  return from_layers(layers, links_override);
}

TrainConfig TrainConfig::from_toml_string(const std::string& text, const std::string& origin,
                                          int links_override) {
  toml::table table;
  try {
    table = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    throw UserError(fmt::format("{}: {}", origin, std::string(e.description())));
  }
  return from_layers({{std::move(table), origin}}, links_override);
}

std::vector<std::string> TrainConfig::keys() {
  TrainConfig c;
  std::vector<std::string> out;
  for (const auto& f : fields(c)) out.push_back(std::string(f.section) + "." + f.key);
  return out;
}


void TrainConfig::validate() const {
  PendulumModel check(model, task);  // model and task ranges
  const auto& p = ppo;
  // Upper bounds are stated limits: beyond them a training diverges to NaN or cannot be held
  // in memory (a rollout is n_steps x copies transitions).
  require(p.learning_rate > 0 && p.learning_rate <= 1,
          fmt::format("ppo.learning_rate must be in (0, 1], got {}", p.learning_rate));
  require(p.n_steps >= 0 && p.n_steps <= 1000000,
          fmt::format("ppo.n_steps must be in 0..1000000 (0: max_episode_steps), got {}", p.n_steps));
  require(p.batch_size >= 2 && p.batch_size <= 10000000,
          fmt::format("ppo.batch_size must be in 2..10000000, got {}", p.batch_size));
  require(p.n_epochs >= 1 && p.n_epochs <= 10000, fmt::format("ppo.n_epochs must be in 1..10000, got {}", p.n_epochs));
  require(p.gamma > 0 && p.gamma <= 1, fmt::format("ppo.gamma must be in (0, 1], got {}", p.gamma));
  require(p.gae_lambda >= 0 && p.gae_lambda <= 1,
          fmt::format("ppo.gae_lambda must be in [0, 1], got {}", p.gae_lambda));
  require(p.clip_range > 0 && p.clip_range < 1,
          fmt::format("ppo.clip_range must be in (0, 1), got {}", p.clip_range));
  require(p.ent_coef >= 0 && p.ent_coef <= 1000, fmt::format("ppo.ent_coef must be in 0..1000, got {}", p.ent_coef));
  require(p.vf_coef >= 0 && p.vf_coef <= 1000, fmt::format("ppo.vf_coef must be in 0..1000, got {}", p.vf_coef));
  require(p.max_grad_norm > 0 && p.max_grad_norm <= 1e6,
          fmt::format("ppo.max_grad_norm must be in (0, 1e6], got {}", p.max_grad_norm));
  require(p.adam_eps > 0 && p.adam_eps <= 1, fmt::format("ppo.adam_eps must be in (0, 1], got {}", p.adam_eps));
  // exp(log_std) is the policy's standard deviation: beyond e^5 (in units of f_cart) or below
  // e^-20 it is no longer a distribution float arithmetic can sample.
  require(p.log_std_init >= -20 && p.log_std_init <= 5,
          fmt::format("ppo.log_std_init must be in -20..5, got {}", p.log_std_init));
  require(p.hidden >= 1 && p.hidden <= 4096, fmt::format("ppo.hidden must be in 1..4096, got {}", p.hidden));
  // Depth 1..8: eight hidden layers of 4096 are already over 10^8 weights per network.
  const auto network = [](const char* name, int layers, int width) {
    require(layers >= 1 && layers <= 8, fmt::format("ppo.{}_layers must be in 1..8, got {}", name, layers));
    require(width >= 0 && width <= 4096, fmt::format("ppo.{}_hidden must be in 0..4096 (0: hidden), got {}", name, width));
  };
  network("actor", p.actor_layers, p.actor_hidden);
  network("critic", p.critic_layers, p.critic_hidden);
  require(p.activation == "tanh" || p.activation == "relu",
          fmt::format("ppo.activation must be tanh or relu, got '{}'", p.activation));
  const auto schedule = [](const char* name, const std::string& value) {
    require(value == "constant" || value == "linear",
            fmt::format("ppo.{} must be constant or linear, got '{}'", name, value));
  };
  schedule("lr_schedule", p.lr_schedule);
  schedule("clip_schedule", p.clip_schedule);
  require(p.backend == "eigen" || p.backend == "torch",
          fmt::format("ppo.backend must be eigen or torch, got '{}'", p.backend));
  require(eval.reward_threshold <= 1, fmt::format("eval.reward_threshold must be <= 1, got {}", eval.reward_threshold));
  require(eval.loss_threshold > 0, fmt::format("eval.loss_threshold must be > 0, got {}", eval.loss_threshold));
  require(eval.n_eval >= 4 && eval.n_eval <= 10000000,
          fmt::format("eval.n_eval must be in 4..10000000, got {}", eval.n_eval));
  require(n_learn >= 1 && n_learn <= 1000000000000L,
          fmt::format("task.n_learn must be in 1..10^12, got {}", n_learn));
  require(eval.n_test >= 1 && eval.n_test <= 1000000,
          fmt::format("task.n_test must be in 1..1000000, got {}", eval.n_test));
  require(eval.required >= 0 && eval.required <= eval.n_test,
          fmt::format("eval.required must be in 0..n_test ({}), got {}", eval.n_test, eval.required));
  require(eval.blowup > 0, fmt::format("eval.blowup must be > 0, got {}", eval.blowup));
  require(eval.reeval_sets >= 0 && eval.reeval_sets <= 1000,
          fmt::format("eval.reeval_sets must be in 0..1000, got {}", eval.reeval_sets));
  require(eval.confirm_sets >= 0 && eval.confirm_sets <= 100,
          fmt::format("eval.confirm_sets must be in 0..100, got {}", eval.confirm_sets));
  require(std::isfinite(eval.confirm_x_init) && eval.confirm_x_init >= 0 && eval.confirm_x_init <= 10,
          fmt::format("eval.confirm_x_init must be in 0..10 (0: the task's x_init), got {}", eval.confirm_x_init));
  require(eval.confirm_x_init == 0 || eval.confirm_sets > 0,
          "eval.confirm_x_init applies only with eval.confirm_sets > 0 (the sets it draws)");
  test_error();  // positions or state
  require(eval.trigger == "gate" || eval.trigger == "every",
          fmt::format("eval.trigger must be gate or every, got '{}'", eval.trigger));
  require(eval.trigger_every >= 1 && eval.trigger_every <= 1000000,
          fmt::format("eval.trigger_every must be in 1..1000000, got {}", eval.trigger_every));
  require(eval.trigger == "every" || eval.trigger_every == 1,
          fmt::format("eval.trigger_every = {} applies only with eval.trigger = \"every\" (it is \"{}\")",
                      eval.trigger_every, eval.trigger));
  require(action == "continuous" || action == "discrete",
          fmt::format("action must be continuous or discrete, got '{}'", action));
  require(copies >= 1 && copies <= 1024, fmt::format("copies must be in 1..1024, got {}", copies));
  require(std::isfinite(hard_starts) && hard_starts >= 0 && hard_starts <= 1,
          fmt::format("run.hard_starts must be in 0..1, got {}", hard_starts));
  require(!eval.confirm_hard_starts || hard_starts > 0,
          "eval.confirm_hard_starts needs run.hard_starts > 0 (the pool it confirms on)");
  require(attempts >= 1 && attempts <= 100, fmt::format("run.attempts must be in 1..100, got {}", attempts));
  require(std::isfinite(train_x_init) && train_x_init >= 0 && train_x_init <= 10,
          fmt::format("train_x_init must be in 0..10 (0: the task's x_init), got {}", train_x_init));
  require(static_cast<long>(rollout_steps()) * copies <= 10000000,
          fmt::format("a rollout of {} steps x {} copies is above the limit of 10^7 transitions", rollout_steps(), copies));
  // A budget below one rollout would still run a whole rollout: refuse it rather than overrun.
  const long one_rollout = static_cast<long>(rollout_steps()) * copies;
  require(max_steps == 0 || max_steps >= one_rollout,
          fmt::format("max_steps ({}) is below one rollout ({} steps x {} cop{} = {} timesteps); give 0 for n_learn "
                      "or at least {}", max_steps, rollout_steps(), copies, copies == 1 ? "y" : "ies", one_rollout,
                      one_rollout));
  require(max_steps >= 0 && max_steps <= 1000000000000L,
          fmt::format("max_steps must be in 0..10^12, got {}", max_steps));
  require(checkpoint_every >= 1, fmt::format("checkpoint_every must be >= 1, got {}", checkpoint_every));
  require(keep_checkpoints >= 1, fmt::format("keep_checkpoints must be >= 1, got {}", keep_checkpoints));
  const auto& cl = curriculum;
  require(cl.values.empty() || cl.schedule.empty(), "curriculum: give values or schedule, not both");
  require(cl.decay_steps >= 0, fmt::format("curriculum.decay_steps must be >= 0, got {}", cl.decay_steps));
  require(!(!cl.values.empty() && !cl.adaptive && cl.decay_steps <= 0),
          "curriculum.values needs decay_steps > 0 (or adaptive = true)");
  require(cl.factor > 0 && cl.factor <= 1, fmt::format("curriculum.factor must be in (0, 1], got {}", cl.factor));
  (void)parse_decay_function(cl.function);  // its one-line error for a bad name, with a curriculum on or not
  require(cl.damping >= 0, fmt::format("curriculum.damping must be >= 0, got {}", cl.damping));
  cl.adaptive_params.check("curriculum.", "adaptive_");
}

std::string TrainConfig::to_toml() const {
  TrainConfig copy = *this;
  toml::table root;
  for (const auto& f : fields(copy)) {
    if (!root.contains(f.section)) root.insert(f.section, toml::table{});
    auto& sec = *root[f.section].as_table();
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, std::uint64_t>) {
            if (*p > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
              sec.insert(f.key, std::to_string(*p));
            else
              sec.insert(f.key, static_cast<std::int64_t>(*p));
          } else if constexpr (std::is_same_v<T, long> || std::is_same_v<T, int>)
            sec.insert(f.key, static_cast<std::int64_t>(*p));
          else
            sec.insert(f.key, *p);
        },
        f.ptr);
  }
  std::ostringstream out;
  out << "# nlinkrl resolved training configuration (every value, defaults included)\n" << root << "\n";
  return out.str();
}

}  // namespace nlinkrl
