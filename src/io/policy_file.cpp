#include "nlinkrl/io/policy_file.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <caffe2/serialize/inline_container.h>
#include <torch/csrc/jit/runtime/graph_executor.h>

#include "nlinkrl/env/model_fields.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/json_integer.hpp"
#include "nlinkrl/util/read_file.hpp"

namespace nlinkrl {

nlohmann::json policy_meta(const PendulumModel& model, const std::string& kind, const std::string& action,
                           int n_test) {
  const auto& o = model.options();
  const bool defaults = o.friction_law == "tanh" && o.integrator == "rk4";
  nlohmann::json fields_model, fields_task;
  visit_model_fields(o, [&](const char* key, const auto& v, bool, bool) { fields_model[key] = v; });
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

void save_policy(const std::string& path, const torch::jit::Module& module, const nlohmann::json& meta) {
  // Serialised to memory first: LibTorch's file writer throws from a destructor on a full disk
  // (the process aborts), and our writer turns every write error into one line.
  std::ostringstream bytes(std::ios::binary);
  try {
    module.save(bytes, {{"meta.json", meta.dump(2)}});
  } catch (const c10::Error& e) {
    throw UserError(fmt::format("cannot serialise policy '{}'", path));
  }
  write_file_atomic(path, bytes.str());
}

namespace {

// Each tensor's record in the zip must hold all of its bytes: LibTorch sizes a storage from
// the pickled shape, not from the record, so a truncated record would be read out of bounds.
// Storages and records are matched by size (largest with largest), which is exact for the
// files nlinkrl writes (one record per parameter).
void check_tensor_records(const std::string& path, const torch::jit::Module& module) {
  caffe2::serialize::PyTorchStreamReader reader(path);
  std::vector<size_t> records, storages;
  for (const auto& name : reader.getAllRecords())
    if (name.rfind("data/", 0) == 0) records.push_back(std::get<1>(reader.getRecord(name)));
  std::set<const void*> seen;
  for (const auto& p : module.named_parameters(true)) {
    if (seen.insert(p.value.storage().data()).second) storages.push_back(p.value.storage().nbytes());
  }
  std::sort(records.rbegin(), records.rend());
  std::sort(storages.rbegin(), storages.rend());
  bool ok = records.size() >= storages.size();
  for (size_t i = 0; ok && i < storages.size(); ++i) ok = records[i] >= storages[i];
  if (!ok)
    throw UserError(fmt::format("policy file '{}' is truncated: a tensor record holds fewer bytes than its shape needs",
                                path));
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
    // A missing version reads as 0, as before; a present one must be a whole number.
    const long version = meta.contains("format_version")
                             ? json_integer_as<long>(meta["format_version"],
                                                     fmt::format("policy file '{}': meta.json format_version", path))
                             : 0;
    if (version > kPolicyFormatVersion)
      throw UserError(fmt::format("policy file '{}' has format version {} (this nlinkrl reads up to {})", path,
                                  version, kPolicyFormatVersion));
    model_from_meta(meta);  // validates the model and task now
    test_error_from_meta(meta);
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("policy file '{}': meta.json has a field of the wrong type: {}", path, e.what()));
  }
  return meta;
}

LoadedPolicy load_policy(const std::string& path) {
  // Stat, never open, first: a FIFO without a writer would block (and /dev/zero never end).
  const std::string why = input_problem(path, kMaxPolicyInput);
  if (!why.empty()) throw UserError(fmt::format("policy file '{}' cannot be read: {}", path, why));
  if (!std::ifstream(path).good()) throw UserError(fmt::format("policy file '{}' cannot be read", path));
  LoadedPolicy p;
  torch::jit::ExtraFilesMap extra{{"meta.json", ""}};
  try {
    p.module = torch::jit::load(path, c10::nullopt, extra);
  } catch (const std::exception&) {
    throw UserError(fmt::format("policy file '{}' is not a valid TorchScript file (truncated or corrupt?)", path));
  }
  try {
    check_tensor_records(path, p.module);
  } catch (const c10::Error&) {
    throw UserError(fmt::format("policy file '{}' is not a valid TorchScript file (truncated or corrupt?)", path));
  }
  for (const auto& param : p.module.named_parameters(true)) {
    const torch::Tensor t = param.value.to(torch::kFloat64).contiguous();
    const double* v = t.data_ptr<double>();
    if (!std::all_of(v, v + t.numel(), [](double x) { return std::isfinite(x); }))
      throw UserError(fmt::format("policy file '{}' has non-finite weights in '{}'", path, param.name));
  }
  if (extra["meta.json"].empty())
    throw UserError(fmt::format("policy file '{}' has no meta.json: not an nlinkrl policy", path));
  p.meta = parse_policy_meta(extra["meta.json"], path);
  const std::optional<PendulumModel> model(model_from_meta(p.meta));
  p.module.eval();
  // One probe call: a module whose input width or output shape does not fit the metadata
  // is caught here with one line instead of deep inside an evaluation.
  try {
    torch::NoGradGuard no_grad;
    const auto out = p.module.forward({torch::zeros({2, model->state_dim()})}).toTensor();
    if (out.dim() != 2 || out.size(0) != 2 || out.size(1) != 1) throw std::runtime_error("shape");
  } catch (const std::exception&) {
    throw UserError(fmt::format("policy file '{}' does not map [B, {}] states to [B, 1] forces as its "
                                "metadata ({} links) says", path, model->state_dim(), model->links()));
  }
  return p;
}

void require_links(const LoadedPolicy& policy, int links) {
  const int have = model_options_from_meta(policy.meta).links;  // type- and range-checked
  if (have != links)
    throw UserError(fmt::format("the policy controls a {}-link pendulum, not a {}-link one", have, links));
}

TorchScriptController::TorchScriptController(torch::jit::Module module) : module_(std::move(module)) {
  // The profiling executor makes the first calls slow; these graphs are tiny.
  torch::jit::getProfilingMode() = false;
  torch::jit::getExecutorMode() = false;
}

void TorchScriptController::forces(const Eigen::MatrixXd& states, Eigen::VectorXd& forces) {
  torch::NoGradGuard no_grad;
  rows_ = states.cast<float>();
  const auto input = torch::from_blob(rows_.data(), {rows_.rows(), rows_.cols()}, torch::kFloat32);
  const torch::Tensor out = module_.forward({input}).toTensor().to(torch::kFloat64).contiguous();
  if (out.numel() != states.rows())
    throw UserError(fmt::format("policy returned {} forces for {} states", out.numel(), states.rows()));
  forces = Eigen::Map<const Eigen::VectorXd>(out.data_ptr<double>(), states.rows());
}

}  // namespace nlinkrl
