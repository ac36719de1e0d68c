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

#include "nlinkrl/config/preset.hpp"
#include "nlinkrl/config/settings.hpp"
#include "nlinkrl/curriculum/decay.hpp"
#include "nlinkrl/env/model_fields.hpp"
#include "nlinkrl/util/activation.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/read_file.hpp"
#include "nlinkrl/util/toml_integer.hpp"

namespace nlinkrl {
namespace {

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

void assign(const Setting& f, const toml::node& n, const std::string& path) {
  const std::string at = where(path, f.section, f.key);
  std::visit(
      [&](auto p) {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, ChoiceRef>) {
          if (!n.is_string()) throw UserError(fmt::format("{} must be a string", at));
          p.set(p.target, *n.value<std::string>(), fmt::format("{}.{}", f.section, f.key));
          return;
        } else {
        using T = std::remove_pointer_t<P>;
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
        }
      },
      f.ptr);
}

void require(bool ok, const std::string& message) {
  if (!ok) throw UserError(message);
}

}  // namespace

// The number of links selects the task defaults before the files' own values apply.
TrainConfig config_from_layers(const std::vector<ConfigLayer>& layers, int links_override) {
  int links = 1;
  std::string links_from = layers.empty() ? std::string("defaults") : layers.back().origin;
  for (const auto& l : layers)
    if (const auto* n = l.table.at_path("model.links").node()) {
      links = toml_integer_as<int>(*n, where(l.origin, "model", "links"));
      links_from = l.origin;
    }
  if (links_override > 0) links = links_override;
  if (links < 1) throw UserError(fmt::format("{}: [model] links must be >= 1", links_from));
  TrainConfig c = TrainConfig::defaults(links);
  const auto all = settings(c);
  for (const auto& l : layers) {
    for (const auto& [section, node] : l.table) {
      const auto* sub = node.as_table();
      if (sub == nullptr)
        throw UserError(fmt::format("{}: '{}' is not a section (expected [model], [task], [ppo], "
                                    "[eval], [curriculum] or [run])", l.origin, section.str()));
      for (const auto& [key, value] : *sub) {
        const Setting* match = nullptr;
        for (const auto& f : all)
          if (section.str() == f.section && key.str() == f.key) match = &f;
        if (match == nullptr)
          throw UserError(fmt::format("{}: unknown key [{}] {}", l.origin, section.str(), key.str()));
        assign(*match, value, l.origin);
      }
    }
  }
  c.model.links = links;
  c.validate();
  return c;
}

namespace {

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

ConfigLayer config_file_layer(const std::string& path) { return {parse_toml_file(path), path}; }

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
  std::vector<ConfigLayer> layers;
  for (const auto& p : paths) layers.push_back({parse_toml_file(p), p});
  return config_from_layers(layers, links_override);
}

TrainConfig TrainConfig::from_toml_string(const std::string& text, const std::string& origin,
                                          int links_override) {
  toml::table table;
  try {
    table = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    throw UserError(fmt::format("{}: {}", origin, std::string(e.description())));
  }
  return config_from_layers({{std::move(table), origin}}, links_override);
}

std::vector<std::string> TrainConfig::keys() {
  TrainConfig c;
  std::vector<std::string> out;
  for (const auto& f : settings(c)) out.push_back(f.name());
  return out;
}

// The table's ranges and choices, then the rules that tie settings together.
void TrainConfig::validate() const {
  PendulumModel check(model, task);  // model and task ranges
  TrainConfig copy = *this;
  for (const Setting& s : settings(copy)) check_range(s);
  (void)Choice<Activation>::parse(ppo.activation, "ppo.activation");  // also a name set in code
  require(eval.required <= eval.n_test,
          fmt::format("eval.required must be in 0..n_test ({}), got {}", eval.n_test, eval.required));
  require(eval.confirm_x_init == 0 || eval.confirm_sets > 0,
          "eval.confirm_x_init applies only with eval.confirm_sets > 0 (the sets it draws)");
  require(eval.trigger == EvalTrigger::kLastStep || eval.min_steps_between == EvalConfig{}.min_steps_between,
          fmt::format("eval.min_steps_between = {} applies only with eval.trigger = \"last-step\" (it is \"{}\")",
                      eval.min_steps_between, eval.trigger));
  require(eval.trigger == EvalTrigger::kEvery || eval.trigger_every == 1,
          fmt::format("eval.trigger_every = {} applies only with eval.trigger = \"every\" (it is \"{}\")",
                      eval.trigger_every, eval.trigger));
  require(!eval.confirm_hard_starts || hard_starts > 0,
          "eval.confirm_hard_starts needs run.hard_starts > 0 (the pool it confirms on)");
  // A rollout is n_steps x copies transitions, held in memory at once.
  require(static_cast<long>(rollout_steps()) * copies <= 10000000,
          fmt::format("a rollout of {} steps x {} copies is above the limit of 10^7 transitions", rollout_steps(), copies));
  // A budget below one rollout would still run a whole rollout: refuse it rather than overrun.
  const long one_rollout = static_cast<long>(rollout_steps()) * copies;
  require(max_steps == 0 || max_steps >= one_rollout,
          fmt::format("max_steps ({}) is below one rollout ({} steps x {} cop{} = {} timesteps); give 0 for n_learn "
                      "or at least {}", max_steps, rollout_steps(), copies, copies == 1 ? "y" : "ies", one_rollout,
                      one_rollout));
  const auto& cl = curriculum;
  require(cl.values.empty() || cl.schedule.empty(), "curriculum: give values or schedule, not both");
  require(!(!cl.values.empty() && !cl.adaptive && cl.decay_steps <= 0),
          "curriculum.values needs decay_steps > 0 (or adaptive = true)");
  (void)parse_decay_function(cl.function);  // its one-line error for a bad name, with a curriculum on or not
  cl.adaptive_params.check("curriculum.", "adaptive_");
}

std::string TrainConfig::to_toml() const {
  TrainConfig copy = *this;
  toml::table root;
  for (const auto& f : settings(copy)) {
    if (!root.contains(f.section)) root.insert(f.section, toml::table{});
    auto& sec = *root[f.section].as_table();
    std::visit(
        [&](auto p) {
          using P = std::decay_t<decltype(p)>;
          if constexpr (std::is_same_v<P, ChoiceRef>) {
            sec.insert(f.key, std::string(p.get(p.target)));
          } else {
            using T = std::remove_pointer_t<P>;
            if constexpr (std::is_same_v<T, std::uint64_t>) {
              if (*p > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
                sec.insert(f.key, std::to_string(*p));
              else
                sec.insert(f.key, static_cast<std::int64_t>(*p));
            } else if constexpr (std::is_same_v<T, long> || std::is_same_v<T, int>)
              sec.insert(f.key, static_cast<std::int64_t>(*p));
            else
              sec.insert(f.key, *p);
          }
        },
        f.ptr);
  }
  std::ostringstream out;
  out << "# nlinkrl resolved training configuration (every value, defaults included)\n" << root << "\n";
  return out.str();
}

}  // namespace nlinkrl
