#include "nlinkrl/sweep/sweep_spec.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "nlinkrl/config/preset.hpp"
#include "nlinkrl/curriculum/curriculum_config.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/parse.hpp"
#include "nlinkrl/util/read_file.hpp"
#include "nlinkrl/util/toml_integer.hpp"

namespace nlinkrl {
namespace {

// A sweep is a list of trainings: a million is far beyond any cluster allocation.
constexpr long kMaxCells = 1000000;


// Short names for the values sweeps vary most (paper 4); anything else by "section.key".
const std::map<std::string, std::string>& aliases() {
  static const std::map<std::string, std::string> a = {
      {"links", "model.links"},           {"action", "run.action"},
      {"seed", "run.seed"},               {"max_steps", "run.max_steps"},
      {"copies", "run.copies"},           {"values", "curriculum.values"},
      {"schedule", "curriculum.schedule"}, {"decay_steps", "curriculum.decay_steps"},
      {"function", "curriculum.function"}, {"factor", "curriculum.factor"},
      {"damping", "curriculum.damping"},  {"adaptive", "curriculum.adaptive"},
      {"length_scale", "model.length_scale"}, {"mass_scale", "model.mass_scale"},
      {"friction", "model.friction"}};
  return a;
}

std::string canonical_key(const std::string& key, const std::string& at) {
  const auto a = aliases().find(key);
  const std::string full = a != aliases().end() ? a->second : key;
  const auto keys = TrainConfig::keys();
  if (std::find(keys.begin(), keys.end(), full) == keys.end())
    throw UserError(fmt::format("{}: unknown training key '{}' (use section.key, e.g. "
                                "curriculum.decay_steps, or an alias such as links, seed, values)", at, key));
  return full;
}

// A results.csv cell must not need quoting: commas become spaces ("1,0.8" -> "1 0.8").
std::string label_of(const SweepValue& v, const std::string& at) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&v)) return fmt::format("{}", *d);
  if (const auto* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  std::string s = std::get<std::string>(v);
  if (s.find_first_of("\"\n\r") != std::string::npos)
    throw UserError(fmt::format("{}: value '{}' contains a quote or a line break", at, s));
  std::replace(s.begin(), s.end(), ',', ' ');
  return s.empty() ? "none" : s;
}

SweepValue scalar(const toml::node& n, const std::string& at) {
  if (const auto i = toml_integer(n)) return *i;
  if (n.is_floating_point()) return *n.value<double>();
  if (n.is_boolean()) return *n.value<bool>();
  if (n.is_string()) return *n.value<std::string>();
  throw UserError(fmt::format("{}: values must be numbers, booleans or strings", at));
}

double rounded(double v) { return std::stod(fmt::format("{:.12g}", v)); }  // 0.1*3 -> 0.3

// range = { start, stop, step } (stop included when hit) or { start, stop, count [, log] }.
std::vector<SweepValue> expand_range(const toml::table& r, const std::string& at) {
  for (const auto& [k, v] : r)
    if (k.str() != "start" && k.str() != "stop" && k.str() != "step" && k.str() != "count" && k.str() != "log")
      throw UserError(fmt::format("{}: unknown range key '{}' (start, stop, step | count, log)", at, k.str()));
  auto number = [&](const char* name) -> const toml::node* {
    const auto* n = r.get(name);
    if (n != nullptr && !(n->is_integer() || n->is_floating_point()))
      throw UserError(fmt::format("{}: range {} must be a number", at, name));
    return n;
  };
  const auto *start = number("start"), *stop = number("stop"), *step = number("step"), *count = number("count");
  if (start == nullptr || stop == nullptr) throw UserError(fmt::format("{}: a range needs start and stop", at));
  if ((step == nullptr) == (count == nullptr))
    throw UserError(fmt::format("{}: a range needs exactly one of step or count", at));
  const double a = *start->value<double>(), b = *stop->value<double>();
  if (!std::isfinite(a) || !std::isfinite(b))
    throw UserError(fmt::format("{}: range start and stop must be finite numbers, got {} and {}", at, a, b));
  if (!std::isfinite(b - a))
    throw UserError(fmt::format("{}: range {}..{} is too wide to step through (its width overflows)", at, a, b));
  if (b < a) throw UserError(fmt::format("{}: range stop {} is below start {}", at, b, a));
  const auto* log = r.get("log");
  if (log != nullptr && !log->is_boolean()) throw UserError(fmt::format("{}: range log must be true or false", at));
  const bool geometric = log != nullptr && *log->value<bool>();
  std::vector<SweepValue> out;
  if (step != nullptr) {
    if (geometric) throw UserError(fmt::format("{}: log ranges take count, not step", at));
    const double h = *step->value<double>();
    if (!(h > 0) || !std::isfinite(h)) throw UserError(fmt::format("{}: range step must be a finite number > 0, got {}", at, h));
    const bool integers = start->is_integer() && stop->is_integer() && step->is_integer();
    const double count_d = std::floor((b - a) / h + 1e-9) + 1;
    if (!(count_d <= 1000000)) throw UserError(fmt::format("{}: range has {:.0f} values (limit 1e6)", at, count_d));
    const long n = static_cast<long>(count_d);
    for (long k = 0; k < n; ++k) {
      if (integers) out.emplace_back(*start->value<std::int64_t>() + k * *step->value<std::int64_t>());
      else out.emplace_back(rounded(a + k * h));
    }
    return out;
  }
  const auto c = toml_integer(*count);
  if (!c || *c < 1 || *c > 1000000)
    throw UserError(fmt::format("{}: range count must be an integer in 1..1e6", at));
  if (geometric && !(a > 0)) throw UserError(fmt::format("{}: a log range needs start > 0", at));
  std::vector<double> v;
  for (std::int64_t k = 0; k < *c; ++k) {
    const double t = *c == 1 ? 0.0 : static_cast<double>(k) / static_cast<double>(*c - 1);
    v.push_back(rounded(geometric ? a * std::pow(b / a, t) : a + t * (b - a)));
  }
  // Integer ends and integral values stay integers (decay steps must be).
  const bool integers = start->is_integer() && stop->is_integer() &&
                        std::all_of(v.begin(), v.end(), [](double x) { return x == std::floor(x); });
  for (double x : v) {
    if (integers) out.emplace_back(static_cast<std::int64_t>(x));
    else out.emplace_back(x);
  }
  return out;
}

std::vector<SweepValue> expand_list_or_range(const toml::node& n, const std::string& at) {
  std::vector<SweepValue> out;
  if (const auto* arr = n.as_array()) {
    for (const auto& v : *arr) out.push_back(scalar(v, at));
  } else if (const auto* r = n.as_table()) {
    out = expand_range(*r, at);
  } else {
    throw UserError(fmt::format("{}: expected a list [..] or a range {{ start, stop, step }}", at));
  }
  if (out.empty()) throw UserError(fmt::format("{}: the axis is empty", at));
  return out;
}

// "1,4n,n" with n = 2 -> "1,8,2": each comma-separated term is a number or <coefficient>n.
std::string apply_pattern(const std::string& pattern, double n, const std::string& at) {
  std::vector<std::string> terms;
  std::stringstream in(pattern);
  std::string term;
  while (std::getline(in, term, ',')) {
    term.erase(0, term.find_first_not_of(" \t"));
    term.erase(term.find_last_not_of(" \t") + 1);
    double v = 0;
    if (!term.empty() && term.back() == 'n') {
      const std::string coef = term.substr(0, term.size() - 1);
      v = (coef.empty() ? 1.0 : parse_double(coef, at + ": pattern term")) * n;
    } else {
      v = parse_double(term, at + ": pattern term");
    }
    terms.push_back(fmt::format("{}", rounded(v)));
  }
  if (terms.empty()) throw UserError(fmt::format("{}: empty pattern", at));
  return fmt::format("{}", fmt::join(terms, ","));
}

SweepAxis parse_axis(const toml::table& t, const std::string& at) {
  for (const auto& [k, v] : t)
    if (k.str() != "key" && k.str() != "values" && k.str() != "range" && k.str() != "pattern" && k.str() != "n")
      throw UserError(fmt::format("{}: unknown key '{}' (key, values | range | pattern with n)", at, k.str()));
  const auto key = t["key"].value<std::string>();
  if (!key) throw UserError(fmt::format("{}: needs key = \"section.key\"", at));
  SweepAxis axis;
  axis.key = canonical_key(*key, at);
  const std::string where = fmt::format("{} ({})", at, axis.key);
  const int given = (t.contains("values") ? 1 : 0) + (t.contains("range") ? 1 : 0) + (t.contains("pattern") ? 1 : 0);
  if (given != 1) throw UserError(fmt::format("{}: give exactly one of values, range or pattern", where));
  if (t.contains("n") != t.contains("pattern")) throw UserError(fmt::format("{}: pattern and n go together", where));
  if (t.contains("pattern")) {
    const auto pattern = t["pattern"].value<std::string>();
    if (!pattern) throw UserError(fmt::format("{}: pattern must be a string like \"1,4n,n\"", where));
    for (const auto& n : expand_list_or_range(*t.get("n"), where + " n")) {
      const double nv = std::holds_alternative<std::int64_t>(n) ? static_cast<double>(std::get<std::int64_t>(n))
                        : std::holds_alternative<double>(n)     ? std::get<double>(n)
                        : throw UserError(fmt::format("{}: n must be numbers", where));
      axis.values.emplace_back(apply_pattern(*pattern, nv, where));
      axis.n_labels.push_back(label_of(n, where));
    }
  } else {
    axis.values = expand_list_or_range(t.contains("values") ? *t.get("values") : *t.get("range"), where);
  }
  for (const auto& v : axis.values) axis.labels.push_back(label_of(v, where));
  std::set<std::string> seen;
  for (const auto& l : axis.labels)
    if (!seen.insert(l).second) throw UserError(fmt::format("{}: value '{}' appears twice", where, l));
  return axis;
}

void set_value(toml::table& root, const std::string& key, const SweepValue& v) {
  const auto dot = key.find('.');
  const std::string section = key.substr(0, dot), name = key.substr(dot + 1);
  if (!root.contains(section)) root.insert(section, toml::table{});
  auto& sec = *root[section].as_table();
  std::visit([&](const auto& x) { sec.insert_or_assign(name, x); }, v);
}

}  // namespace

SweepSpec SweepSpec::from_file(const std::string& path) {
  return from_string(read_file(path), path);
}

SweepSpec SweepSpec::from_string(const std::string& text, const std::string& origin) {
  toml::table root;
  try {
    root = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    throw UserError(fmt::format("{}:{}:{}: {}", origin, e.source().begin.line, e.source().begin.column,
                                std::string(e.description())));
  }
  SweepSpec spec;
  spec.origin_ = origin;
  for (const auto& [k, v] : root)
    if (k.str() != "sweep" && k.str() != "fixed" && k.str() != "axis")
      throw UserError(fmt::format("{}: unknown key '{}' (expected [sweep], [fixed] and [[axis]])", origin, k.str()));

  long cases = 0;
  std::int64_t first_seed = 0;
  if (const auto* s = root.get("sweep")) {
    if (!s->is_table()) throw UserError(fmt::format("{}: 'sweep' must be a table", origin));
    for (const auto& [k, v] : *s->as_table()) {
      const std::string at = fmt::format("{}: [sweep] {}", origin, k.str());
      if (k.str() == "preset") {
        if (!v.is_string()) throw UserError(fmt::format("{} must be the name of a preset", at));
        spec.preset_ = *v.value<std::string>();
        find_preset(spec.preset_);  // an unknown name fails here, not at the first cell
        continue;
      }
      if (k.str() != "cases" && k.str() != "first_seed")
        throw UserError(fmt::format("{}: unknown key [sweep] {} (cases, first_seed, preset)", origin, k.str()));
      const auto i = toml_integer(v);
      if (!i || *i < (k.str() == "cases" ? 1 : 0))
        throw UserError(fmt::format("{} must be an integer >= {}", at, k.str() == "cases" ? 1 : 0));
      (k.str() == "cases" ? cases : first_seed) = *i;
    }
    if (cases > kMaxCells)
      throw UserError(fmt::format("{}: [sweep] cases = {} is above the limit of {} cells", origin, cases, kMaxCells));
    if (first_seed > std::numeric_limits<std::int64_t>::max() - cases)
      throw UserError(fmt::format("{}: [sweep] first_seed + cases overflows the seed range", origin));
  }

  toml::table fixed;
  if (const auto* f = root.get("fixed")) {
    if (!f->is_table()) throw UserError(fmt::format("{}: 'fixed' must be a table of [fixed.<section>]", origin));
    fixed = *f->as_table();
    for (const auto& [section, sub] : fixed) {
      if (!sub.is_table())
        throw UserError(fmt::format("{}: [fixed] {} must be a section, e.g. [fixed.ppo]", origin, section.str()));
      for (const auto& [key, value] : *sub.as_table())
        canonical_key(std::string(section.str()) + "." + std::string(key.str()), origin + ": [fixed]");
    }
  }

  if (const auto* a = root.get("axis")) {
    const auto* arr = a->as_array();
    if (arr == nullptr || !arr->is_array_of_tables())
      throw UserError(fmt::format("{}: axes are [[axis]] tables", origin));
    for (std::size_t i = 0; i < arr->size(); ++i)
      spec.axes_.push_back(parse_axis(*arr->get(i)->as_table(), fmt::format("{}: axis {}", origin, i + 1)));
  }
  if (cases > 0) {
    SweepAxis seeds;
    seeds.key = "run.seed";
    for (long c = 0; c < cases; ++c) {
      seeds.values.emplace_back(static_cast<std::int64_t>(first_seed + c));
      seeds.labels.push_back(std::to_string(first_seed + c));
    }
    spec.axes_.push_back(seeds);
  }
  // The grid's size, checked as it grows: 10^12 cells must be an error, not a gigabyte list.
  long cells = 1;
  for (const auto& axis : spec.axes_) {
    cells *= static_cast<long>(axis.values.size());
    if (cells > kMaxCells)
      throw UserError(fmt::format("{}: the grid has more than {} cells (the limit); split the sweep", origin, kMaxCells));
  }
  std::set<std::string> keys;
  for (const auto& axis : spec.axes_) {
    if (!keys.insert(axis.key).second)
      throw UserError(fmt::format("{}: '{}' is varied twice (an axis and [sweep] cases both set the seed?)",
                                  origin, axis.key == "run.seed" ? "seed" : axis.key));
    if (fixed.at_path(axis.key).node() != nullptr)
      throw UserError(fmt::format("{}: '{}' is both fixed and varied", origin, axis.key));
  }
  std::ostringstream f_text, c_text;
  f_text << fixed;
  spec.fixed_toml_ = f_text.str();
  c_text << root;
  spec.canonical_ = c_text.str() + "\n";
  return spec;
}

std::vector<std::string> SweepSpec::axis_columns() const {
  std::vector<std::string> cols;
  for (const auto& a : axes_) {
    cols.push_back(a.key == "run.seed" ? "seed" : a.key);
    if (!a.n_labels.empty()) cols.push_back(a.key + ".n");
  }
  return cols;
}

long SweepSpec::size() const {
  long n = 1;
  for (const auto& a : axes_) n *= static_cast<long>(a.values.size());
  return n;
}

std::vector<std::string> SweepSpec::labels(long index) const {
  if (index < 0 || index >= size()) throw UserError(fmt::format("cell {} is outside the grid", index));
  std::vector<std::size_t> pos(axes_.size());
  long rest = index;
  for (std::size_t k = axes_.size(); k-- > 0;) {  // last axis fastest, as cell()
    const long n = static_cast<long>(axes_[k].values.size());
    pos[k] = static_cast<std::size_t>(rest % n);
    rest /= n;
  }
  std::vector<std::string> out;
  for (std::size_t k = 0; k < axes_.size(); ++k) {
    out.push_back(axes_[k].labels[pos[k]]);
    if (!axes_[k].n_labels.empty()) out.push_back(axes_[k].n_labels[pos[k]]);
  }
  return out;
}

SweepCell SweepSpec::cell(long index) const {
  if (index < 0 || index >= size()) throw UserError(fmt::format("cell {} is outside the grid", index));
  toml::table table = toml::parse(fixed_toml_);
  std::vector<std::size_t> pos(axes_.size());
  long rest = index;
  for (std::size_t k = axes_.size(); k-- > 0;) {  // last axis fastest
    const long n = static_cast<long>(axes_[k].values.size());
    pos[k] = static_cast<std::size_t>(rest % n);
    rest /= n;
  }
  SweepCell cell;
  cell.index = index;
  for (std::size_t k = 0; k < axes_.size(); ++k) {
    set_value(table, axes_[k].key, axes_[k].values[pos[k]]);
    cell.labels.push_back(axes_[k].labels[pos[k]]);
    if (!axes_[k].n_labels.empty()) cell.labels.push_back(axes_[k].n_labels[pos[k]]);
  }
  const std::string where = fmt::format("{} (cell {})", origin_, index);
  // Through its text, as a training's --config would read it: a cell's values are the bits
  // its config.toml gives back.
  std::ostringstream text;
  text << table;
  try {
    table = toml::parse(text.str(), where);
    // [sweep] preset: the preset's layers for the cell's number of links, then the cell's values.
    std::vector<ConfigLayer> layers;
    if (!preset_.empty()) {
      const auto* n = table.at_path("model.links").node();
      layers = preset_layers(preset_, n != nullptr ? n->value<int>().value_or(1) : 1);
    }
    layers.push_back({std::move(table), where});
    cell.config = config_from_layers(layers);
    make_curriculum(cell.config.curriculum, cell.config.model.links);
  } catch (const UserError& e) {
    const std::string m = e.what();
    throw UserError(m.rfind(where, 0) == 0 ? m : fmt::format("{}: {}", where, m));
  }
  return cell;
}

std::vector<long> SweepSpec::shard(int i, int n) const {
  std::vector<long> out;
  for (long c = i - 1; c < size(); c += n) out.push_back(c);
  return out;
}

std::pair<int, int> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  const auto bad = [&] { return UserError(fmt::format("--shard '{}' must be i/n with 1 <= i <= n", excerpt(text))); };
  if (slash == std::string::npos) throw bad();
  // Decimal digits only, as integer options are read: no sign, no spaces (stoi took " 1", "+1").
  const auto digits = [](const std::string& s) {
    return !s.empty() && s.size() <= 9 && s.find_first_not_of("0123456789") == std::string::npos;
  };
  const std::string a = text.substr(0, slash), b = text.substr(slash + 1);
  if (!digits(a) || !digits(b)) throw bad();
  const int i = std::stoi(a), n = std::stoi(b);
  if (n < 1 || i < 1 || i > n) throw bad();
  return {i, n};
}

}  // namespace nlinkrl
