#include "nlinkrl/io/policy_file.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "nlinkrl/env/model_fields.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/io/native_policy.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/json_integer.hpp"
#include "nlinkrl/util/parse.hpp"
#include "nlinkrl/util/read_file.hpp"

namespace nlinkrl {

nlohmann::json policy_meta(const PendulumModel& model, const std::string& kind, const std::string& action,
                           int n_test) {
  const auto& o = model.options();
  const bool defaults = o.friction_law == "tanh" && o.integrator == "rk4" && o.link_inertia == ModelOptions{}.link_inertia;
  nlohmann::json fields_model, fields_task;
  visit_model_fields(o, [&](const char* key, const auto& v, bool, bool) { fields_model[key] = v; });
  // Newer than format version 2: written only when it differs from the paper's value, so the
  // files of every earlier setting keep their bytes (a reader takes 0.5 when it is absent).
  if (o.link_inertia == ModelOptions{}.link_inertia) fields_model.erase("link_inertia");
  visit_task_fields(model.task(), [&](const char* key, const auto& v, bool, bool) { fields_task[key] = v; });
  fields_task["n_test"] = n_test > 0 ? n_test : EvalProtocol::default_n_test(model.links());
  return {
      {"format", kPolicyFormat},
      {"format_version", defaults ? 1 : kPolicyFormatVersion},
      {"kind", kind},
      {"action", action},
      {"links", model.links()},
      {"state_names", model.state_names()},
      {"model", fields_model},
      {"task", fields_task},
  };
}

namespace {

template <class T>
T field(const nlohmann::json& j, const char* section, const char* key) {
  try {
    const auto& v = j.at(section).at(key);
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>)
      return json_integer_as<T>(v, fmt::format("policy metadata {}.{}", section, key));
    else
      return v.get<T>();
  } catch (const nlohmann::json::exception&) {
    throw UserError(fmt::format("policy metadata lacks a valid {}.{}", section, key));
  }
}

// A field that files of format version 1 do not have: their value is the default.
template <class T>
T field_or(const nlohmann::json& j, const char* section, const char* key, T fallback) {
  if (!j.contains(section) || !j.at(section).contains(key)) return fallback;
  return field<T>(j, section, key);
}

// Reads each field of env/model_fields.hpp's list; those a format-1 file lacks keep their default.
struct MetaReader {
  const nlohmann::json& meta;
  const char* section;
  template <class T>
  void operator()(const char* key, T& v, bool /*in_config*/, bool since_v2) const {
    v = since_v2 ? field_or<T>(meta, section, key, v) : field<T>(meta, section, key);
  }
};

}  // namespace

ModelOptions model_options_from_meta(const nlohmann::json& m) {
  ModelOptions o;
  visit_model_fields(o, MetaReader{m, "model"});
  return o;
}

TaskParams task_from_meta(const nlohmann::json& m) {
  TaskParams t;
  visit_task_fields(t, MetaReader{m, "task"});
  return t;
}

int n_test_from_meta(const nlohmann::json& m) {
  const int n = field_or<int>(m, "task", "n_test", EvalProtocol::default_n_test(model_options_from_meta(m).links));
  if (n < 1 || n > 1000000) throw UserError(fmt::format("policy metadata task.n_test = {} is not in 1..1000000", n));
  return n;
}

void record_test_error(nlohmann::json& meta, TestError criterion) { meta["test_error"] = test_error_name(criterion); }

std::optional<TestError> test_error_from_meta(const nlohmann::json& meta) {
  const auto it = meta.find("test_error");
  if (it == meta.end()) return std::nullopt;
  if (!it->is_string()) throw UserError("policy metadata has a test_error that is not a string");
  return parse_test_error(it->get<std::string>(), "policy metadata test_error");
}

PendulumModel model_from_meta(const nlohmann::json& meta) {
  return PendulumModel(model_options_from_meta(meta), task_from_meta(meta));
}

void save_policy(const std::string& path, const PolicyModuleSpec& module, const nlohmann::json& meta) {
  // Serialised to memory first (inside the plugin): LibTorch's file writer throws from a
  // destructor on a full disk (the process aborts), and our writer turns every write error
  // into one line.
  std::string bytes;
  try {
    bytes = torch_plugin().policy_bytes(module, meta.dump(2));
  } catch (const UserError& e) {
    throw UserError(fmt::format("cannot serialise policy '{}': {}", path, e.what()));
  }
  write_file_atomic(path, bytes);
}

namespace {

// Every field of meta.json besides the model and task values themselves (model_from_meta):
// types, ranges and the agreement of the parts with each other. The tensors are checked
// against the result by load_policy's probe call.
void check_meta_fields(const nlohmann::json& meta, const std::string& path, long version) {
  const auto bad = [&](const std::string& what) {
    return UserError(fmt::format("policy file '{}': meta.json {}", path, what));
  };
  for (const char* section : {"model", "task"})
    if (!meta.contains(section) || !meta.at(section).is_object()) throw bad(fmt::format("has no \"{}\" object", section));
  // Only keys this reader simulates: an unknown one would be ignored, the system silently another.
  std::set<std::string> model_keys, task_keys{"n_test", "n_learn"};
  ModelOptions o;
  visit_model_fields(o, [&](const char* key, auto&, bool, bool) { model_keys.insert(key); });
  TaskParams t;
  visit_task_fields(t, [&](const char* key, auto&, bool, bool) { task_keys.insert(key); });
  for (const auto& [section, keys] : {std::pair{"model", &model_keys}, std::pair{"task", &task_keys}})
    for (const auto& item : meta.at(section).items())
      if (!keys->count(item.key()))
        throw bad(fmt::format("has {}.{}, which this nlinkrl does not know (a newer file?)", section, item.key()));
  const ModelOptions model = model_options_from_meta(meta);
  // The version is the lowest that can simulate the model, as policy_meta writes it.
  const long needed = model.friction_law == "tanh" && model.integrator == "rk4" &&
                              model.link_inertia == ModelOptions{}.link_inertia
                          ? 1
                          : 2;
  if (version != needed)
    throw bad(fmt::format("format_version {} does not fit its model (friction_law '{}', integrator '{}', "
                          "link_inertia {}: version {})",
                          version, model.friction_law, model.integrator, model.link_inertia, needed));
  const auto text_field = [&](const char* key) {
    if (!meta.contains(key) || !meta.at(key).is_string()) throw bad(fmt::format("has no text field \"{}\"", key));
    return meta.at(key).get<std::string>();
  };
  const std::string kind = text_field("kind"), action = text_field("action");
  if (kind != "ppo" && kind != "lqr") throw bad(fmt::format("kind '{}' is not ppo or lqr", excerpt(kind)));
  if (action != "continuous" && !(action == "discrete" && kind == "ppo"))
    throw bad(fmt::format("action '{}' is not {}", excerpt(action), kind == "ppo" ? "continuous or discrete" : "continuous"));
  if (!meta.contains("links")) throw bad("has no \"links\"");
  const int links = json_integer_as<int>(meta.at("links"), fmt::format("policy file '{}': meta.json links", path));
  if (links != model.links) throw bad(fmt::format("links = {} but model.links = {}", links, model.links));
  const std::vector<std::string> names = PendulumModel(model, task_from_meta(meta)).state_names();
  if (!meta.contains("state_names") || meta.at("state_names") != nlohmann::json(names))
    throw bad(fmt::format("state_names is not the {} names of a {}-link state ({}, ..., {})", names.size(), links,
                          names.front(), names.back()));
  if (meta.contains("seed")) json_integer_as<std::uint64_t>(meta.at("seed"), fmt::format("policy file '{}': meta.json seed", path));
  if (meta.contains("timesteps"))
    json_integer_as<std::uint64_t>(meta.at("timesteps"), fmt::format("policy file '{}': meta.json timesteps", path));
  if (meta.contains("nlinkrl_version") && !meta.at("nlinkrl_version").is_string()) throw bad("nlinkrl_version is not text");
  n_test_from_meta(meta);
  if (meta.at("task").contains("n_learn")) {
    const auto n = json_integer_as<long>(meta.at("task").at("n_learn"), fmt::format("policy file '{}': meta.json task.n_learn", path));
    if (n < 1 || n > 1000000000000L) throw bad(fmt::format("task.n_learn = {} is not in 1..10^12", n));
  }
}

}  // namespace

nlohmann::json parse_policy_meta(const std::string& text, const std::string& path) {
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    throw UserError(fmt::format("policy file '{}': meta.json is not valid JSON", path));
  }
  if (!meta.is_object())
    throw UserError(fmt::format("policy file '{}': meta.json is not a JSON object", path));
  try {
    if (meta.value("format", "") != kPolicyFormat)
      throw UserError(fmt::format("policy file '{}': meta.json is not an nlinkrl policy's", path));
    if (!meta.contains("format_version"))
      throw UserError(fmt::format("policy file '{}': meta.json has no format_version", path));
    const long version =
        json_integer_as<long>(meta["format_version"], fmt::format("policy file '{}': meta.json format_version", path));
    if (version > kPolicyFormatVersion)
      throw UserError(fmt::format("policy file '{}' has format version {} (this nlinkrl reads up to {})", path,
                                  version, kPolicyFormatVersion));
    if (version < 1)
      throw UserError(fmt::format("policy file '{}' has format version {} (versions start at 1)", path, version));
    try {
      model_from_meta(meta);  // validates the model and task now
    } catch (const UserError& e) {  // the model's own line, with the file it came from
      throw UserError(fmt::format("policy file '{}': meta.json: {}", path, e.what()));
    }
    check_meta_fields(meta, path, version);
    test_error_from_meta(meta);
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("policy file '{}': meta.json has a field of the wrong type: {}", path, e.what()));
  }
  return meta;
}

TorchPolicy& LoadedPolicy::torch_policy() const {
  std::lock_guard<std::mutex> lock(torch->mutex);
  if (!torch->policy) {
    if (spec) {
      const std::string b = torch_plugin().policy_bytes(*spec, meta.dump(2));
      torch->policy = torch_plugin().open(path, &b);
    } else {
      torch->policy = torch_plugin().open(path, nullptr);
    }
  }
  return *torch->policy;
}

LoadedPolicy load_policy(const std::string& path) {
  // Stat, never open, first: a FIFO without a writer would block (and /dev/zero never end).
  const std::string why = input_problem(path, kMaxPolicyInput);
  if (!why.empty()) throw UserError(fmt::format("policy file '{}' cannot be read: {}", path, why));
  std::string bytes;
  try {
    bytes = read_file(path, kMaxPolicyInput);
  } catch (const UserError&) {
    throw UserError(fmt::format("policy file '{}' cannot be read", path));
  }
  LoadedPolicy p;
  p.path = path;
  NativePolicy native = read_native_policy(std::move(bytes), path);
  if (native.fast) {
    p.meta = std::move(native.meta);
    p.fast = std::move(native.fast);
    return p;
  }
  // Not one of ours as far as the native reader sees: LibTorch opens (and checks) it.
  p.why_not_fast = native.why_not;
  p.meta = parse_policy_meta(p.torch_policy().meta_json(), path);
  return p;
}

LoadedPolicy in_memory_policy(const PolicyModuleSpec& module, const nlohmann::json& meta) {
  LoadedPolicy p;
  p.path = "(in memory)";
  p.meta = meta;
  p.fast = std::make_shared<const MlpController>(mlp_of(module));
  p.spec = std::make_shared<const PolicyModuleSpec>(module);  // LibTorch builds it only for --torchscript
  return p;
}

void require_links(const nlohmann::json& meta, int links) {
  const int have = model_options_from_meta(meta).links;  // type- and range-checked
  if (have != links)
    throw UserError(fmt::format("the policy controls a {}-link pendulum, not a {}-link one", have, links));
}

void require_links(const LoadedPolicy& policy, int links) { require_links(policy.meta, links); }

}  // namespace nlinkrl
