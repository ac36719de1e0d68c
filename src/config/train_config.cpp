#include "nlinkrl/config/train_config.hpp"

#include <cmath>
#include <functional>
#include <sstream>
#include <variant>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "nlinkrl/util/error.hpp"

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
  return {
      {"model", "links", &c.model.links},
      {"model", "cart_mass", &c.model.cart_mass},
      {"model", "link_mass", &c.model.link_mass},
      {"model", "link_length", &c.model.link_length},
      {"model", "gravity", &c.model.gravity},
      {"model", "length_scale", &c.model.length_scale},
      {"model", "mass_scale", &c.model.mass_scale},
      {"model", "friction", &c.model.friction},
      {"model", "friction_eps", &c.model.friction_eps},
      {"model", "friction_law", &c.model.friction_law},
      {"model", "substeps", &c.model.substeps},
      {"model", "integrator", &c.model.integrator},
      {"model", "rho_inf", &c.model.rho_inf},
      {"task", "force_max", &c.task.force_max},
      {"task", "chi_x", &c.task.chi_x},
      {"task", "chi_phi", &c.task.chi_phi},
      {"task", "max_test_error", &c.task.max_test_error},
      {"task", "w_p", &c.task.w_p},
      {"task", "n_learn", &c.task.n_learn},
      {"task", "max_episode_steps", &c.task.max_episode_steps},
      {"task", "n_test", &c.task.n_test},
      {"task", "x_init", &c.task.x_init},
      {"task", "time_limit", &c.task.time_limit},
      {"ppo", "learning_rate", &c.ppo.learning_rate},
      {"ppo", "n_steps", &c.ppo.n_steps},
      {"ppo", "batch_size", &c.ppo.batch_size},
      {"ppo", "n_epochs", &c.ppo.n_epochs},
      {"ppo", "gamma", &c.ppo.gamma},
      {"ppo", "gae_lambda", &c.ppo.gae_lambda},
      {"ppo", "clip_range", &c.ppo.clip_range},
      {"ppo", "ent_coef", &c.ppo.ent_coef},
      {"ppo", "vf_coef", &c.ppo.vf_coef},
      {"ppo", "max_grad_norm", &c.ppo.max_grad_norm},
      {"ppo", "adam_eps", &c.ppo.adam_eps},
      {"ppo", "log_std_init", &c.ppo.log_std_init},
      {"ppo", "hidden", &c.ppo.hidden},
      {"ppo", "normalize_advantage", &c.ppo.normalize_advantage},
      {"ppo", "backend", &c.ppo.backend},
      {"eval", "reward_threshold", &c.eval.reward_threshold},
      {"eval", "loss_threshold", &c.eval.loss_threshold},
      {"eval", "n_eval", &c.eval.n_eval},
      {"eval", "required", &c.eval.required},
      {"eval", "blowup", &c.eval.blowup},
      {"eval", "test_error", &c.eval.test_error},
      {"eval", "reeval_sets", &c.eval.reeval_sets},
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
      {"run", "checkpoint_every", &c.checkpoint_every},
      {"run", "keep_checkpoints", &c.keep_checkpoints},
  };
}

std::string where(const std::string& path, const char* section, const char* key) {
  return fmt::format("{}: [{}] {}", path, section, key);
}

template <class T>
T integer(const toml::node& n, const std::string& at) {
  auto v = n.value<std::int64_t>();
  if (!v || !n.is_integer()) throw UserError(fmt::format("{} must be an integer", at));
  return static_cast<T>(*v);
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
          const auto v = integer<std::int64_t>(n, at);
          if (v < 0) throw UserError(fmt::format("{} must be >= 0", at));
          *p = static_cast<std::uint64_t>(v);
        } else {
          *p = integer<T>(n, at);
        }
      },
      f.ptr);
}

void require(bool ok, const std::string& message) {
  if (!ok) throw UserError(message);
}

TrainConfig from_table(const toml::table& table, const std::string& path, int links_override) {
  // The number of links selects the task defaults before the file's own values apply.
  int links = 1;
  if (const auto* n = table.at_path("model.links").node()) links = integer<int>(*n, where(path, "model", "links"));
  if (links_override > 0) links = links_override;
  if (links < 1) throw UserError(fmt::format("{}: [model] links must be >= 1", path));
  TrainConfig c = TrainConfig::defaults(links);
  const auto all = fields(c);
  for (const auto& [section, node] : table) {
    const auto* sub = node.as_table();
    if (sub == nullptr)
      throw UserError(fmt::format("{}: '{}' is not a section (expected [model], [task], [ppo], "
                                  "[eval], [curriculum] or [run])", path, section.str()));
    for (const auto& [key, value] : *sub) {
      const Field* match = nullptr;
      for (const auto& f : all)
        if (section.str() == f.section && key.str() == f.key) match = &f;
      if (match == nullptr)
        throw UserError(fmt::format("{}: unknown key [{}] {}", path, section.str(), key.str()));
      assign(*match, value, path);
    }
  }
  c.model.links = links;
  c.validate();
  return c;
}
}  // namespace

TrainConfig TrainConfig::defaults(int links) {
  TrainConfig c;
  c.model.links = links;
  c.task = PendulumModel::default_task(links);
  return c;
}

TrainConfig TrainConfig::from_toml_file(const std::string& path, int links_override) {
  toml::table table;
  try {
    table = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    const auto& src = e.source();
    throw UserError(fmt::format("{}:{}:{}: {}", path, src.begin.line, src.begin.column,
                                std::string(e.description())));
  }
  return from_table(table, path, links_override);
}

TrainConfig TrainConfig::from_toml_string(const std::string& text, const std::string& origin,
                                          int links_override) {
  toml::table table;
  try {
    table = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    throw UserError(fmt::format("{}: {}", origin, std::string(e.description())));
  }
  return from_table(table, origin, links_override);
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
  require(p.learning_rate > 0 && std::isfinite(p.learning_rate),
          fmt::format("ppo.learning_rate must be > 0, got {}", p.learning_rate));
  require(p.n_steps >= 0, fmt::format("ppo.n_steps must be >= 0, got {}", p.n_steps));
  require(p.batch_size >= 2, fmt::format("ppo.batch_size must be >= 2, got {}", p.batch_size));
  require(p.n_epochs >= 1, fmt::format("ppo.n_epochs must be >= 1, got {}", p.n_epochs));
  require(p.gamma > 0 && p.gamma <= 1, fmt::format("ppo.gamma must be in (0, 1], got {}", p.gamma));
  require(p.gae_lambda >= 0 && p.gae_lambda <= 1,
          fmt::format("ppo.gae_lambda must be in [0, 1], got {}", p.gae_lambda));
  require(p.clip_range > 0 && p.clip_range < 1,
          fmt::format("ppo.clip_range must be in (0, 1), got {}", p.clip_range));
  require(p.ent_coef >= 0, fmt::format("ppo.ent_coef must be >= 0, got {}", p.ent_coef));
  require(p.vf_coef >= 0, fmt::format("ppo.vf_coef must be >= 0, got {}", p.vf_coef));
  require(p.max_grad_norm > 0, fmt::format("ppo.max_grad_norm must be > 0, got {}", p.max_grad_norm));
  require(p.adam_eps > 0, fmt::format("ppo.adam_eps must be > 0, got {}", p.adam_eps));
  require(std::isfinite(p.log_std_init), "ppo.log_std_init must be finite");
  require(p.hidden >= 1 && p.hidden <= 4096, fmt::format("ppo.hidden must be in 1..4096, got {}", p.hidden));
  require(p.backend == "eigen" || p.backend == "torch",
          fmt::format("ppo.backend must be eigen or torch, got '{}'", p.backend));
  require(eval.reward_threshold <= 1, fmt::format("eval.reward_threshold must be <= 1, got {}", eval.reward_threshold));
  require(eval.loss_threshold > 0, fmt::format("eval.loss_threshold must be > 0, got {}", eval.loss_threshold));
  require(eval.n_eval >= 4, fmt::format("eval.n_eval must be >= 4, got {}", eval.n_eval));
  require(eval.required >= 0 && eval.required <= task.n_test,
          fmt::format("eval.required must be in 0..n_test ({}), got {}", task.n_test, eval.required));
  require(eval.blowup > 0, fmt::format("eval.blowup must be > 0, got {}", eval.blowup));
  require(eval.reeval_sets >= 0, fmt::format("eval.reeval_sets must be >= 0, got {}", eval.reeval_sets));
  test_error();  // positions or state
  require(action == "continuous" || action == "discrete",
          fmt::format("action must be continuous or discrete, got '{}'", action));
  require(max_steps >= 0, fmt::format("max_steps must be >= 0, got {}", max_steps));
  require(copies >= 1 && copies <= 100000, fmt::format("copies must be in 1..100000, got {}", copies));
  require(checkpoint_every >= 1, fmt::format("checkpoint_every must be >= 1, got {}", checkpoint_every));
  require(keep_checkpoints >= 1, fmt::format("keep_checkpoints must be >= 1, got {}", keep_checkpoints));
  const auto& cl = curriculum;
  require(cl.values.empty() || cl.schedule.empty(), "curriculum: give values or schedule, not both");
  require(cl.decay_steps >= 0, fmt::format("curriculum.decay_steps must be >= 0, got {}", cl.decay_steps));
  require(!(!cl.values.empty() && !cl.adaptive && cl.decay_steps <= 0),
          "curriculum.values needs decay_steps > 0 (or adaptive = true)");
  require(cl.factor > 0 && cl.factor <= 1, fmt::format("curriculum.factor must be in (0, 1], got {}", cl.factor));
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
          if constexpr (std::is_same_v<T, std::uint64_t> || std::is_same_v<T, long> ||
                        std::is_same_v<T, int>)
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
