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

#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

nlohmann::json policy_meta(const PendulumModel& model, const std::string& kind, const std::string& action) {
  const auto& o = model.options();
  const auto& t = model.task();
  const bool defaults = o.friction_law == "tanh" && o.integrator == "rk4";
  return {
      {"format", kPolicyFormat},
      {"format_version", defaults ? 1 : kPolicyFormatVersion},
      {"kind", kind},
      {"action", action},
      {"links", model.links()},
      {"state_names", model.state_names()},
      {"model",
       {{"links", o.links}, {"cart_mass", o.cart_mass}, {"link_mass", o.link_mass},
        {"link_length", o.link_length}, {"gravity", o.gravity}, {"length_scale", o.length_scale},
        {"mass_scale", o.mass_scale}, {"friction", o.friction}, {"friction_eps", o.friction_eps},
        {"friction_law", o.friction_law}, {"substeps", o.substeps}, {"integrator", o.integrator},
        {"rho_inf", o.rho_inf}, {"dt", o.dt}}},
      {"task",
       {{"force_max", t.force_max}, {"chi_x", t.chi_x}, {"chi_phi", t.chi_phi},
        {"max_test_error", t.max_test_error}, {"w_p", t.w_p}, {"n_learn", t.n_learn},
        {"max_episode_steps", t.max_episode_steps}, {"n_test", t.n_test}, {"x_init", t.x_init},
        {"time_limit", t.time_limit}}},
  };
}

namespace {

template <class T>
T field(const nlohmann::json& j, const char* section, const char* key) {
  try {
    const auto& v = j.at(section).at(key);
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      // Whole numbers only, within the type: JSON's get<int> would truncate 2.5 and wrap 2^32+1.
      const bool in_range = v.is_number_integer() &&
                            (v.is_number_unsigned() ? v.get<std::uint64_t>() <= static_cast<std::uint64_t>(
                                                                                   std::numeric_limits<T>::max())
                                                    : v.get<std::int64_t>() >= std::numeric_limits<T>::min() &&
                                                          v.get<std::int64_t>() <= std::numeric_limits<T>::max());
      if (!in_range)
        throw UserError(fmt::format("policy metadata {}.{} = {} is not a whole number in {}..{}", section, key,
                                    v.dump(), std::numeric_limits<T>::min(), std::numeric_limits<T>::max()));
    }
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

}  // namespace

ModelOptions model_options_from_meta(const nlohmann::json& m) {
  ModelOptions o;
  o.links = field<int>(m, "model", "links");
  o.cart_mass = field<double>(m, "model", "cart_mass");
  o.link_mass = field<double>(m, "model", "link_mass");
  o.link_length = field<double>(m, "model", "link_length");
  o.gravity = field<double>(m, "model", "gravity");
  o.length_scale = field<double>(m, "model", "length_scale");
  o.mass_scale = field<double>(m, "model", "mass_scale");
  o.friction = field<double>(m, "model", "friction");
  o.friction_eps = field<double>(m, "model", "friction_eps");
  o.friction_law = field_or<std::string>(m, "model", "friction_law", o.friction_law);
  o.substeps = field<int>(m, "model", "substeps");
  o.integrator = field_or<std::string>(m, "model", "integrator", o.integrator);
  o.rho_inf = field_or<double>(m, "model", "rho_inf", o.rho_inf);
  o.dt = field<double>(m, "model", "dt");
  return o;
}

TaskParams task_from_meta(const nlohmann::json& m) {
  TaskParams t;
  t.force_max = field<double>(m, "task", "force_max");
  t.chi_x = field<double>(m, "task", "chi_x");
  t.chi_phi = field<double>(m, "task", "chi_phi");
  t.max_test_error = field<double>(m, "task", "max_test_error");
  t.w_p = field<double>(m, "task", "w_p");
  t.n_learn = field<int>(m, "task", "n_learn");
  t.max_episode_steps = field<int>(m, "task", "max_episode_steps");
  t.n_test = field<int>(m, "task", "n_test");
  t.x_init = field<double>(m, "task", "x_init");
  t.time_limit = field_or<bool>(m, "task", "time_limit", t.time_limit);
  return t;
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

void record_obs_normalization(nlohmann::json& meta) {
  meta["obs_normalization"] = {{"epsilon", ObsNormalizer::kEpsilon}, {"clip", ObsNormalizer::kClip}};
}

torch::jit::Module actor_module(const ActorCritic& policy, double force_max, const ObsNormalizer* normalizer) {
  torch::NoGradGuard no_grad;
  torch::jit::Module m("NlinkrlActor");
  const auto& layers = policy.actor_layers();
  for (size_t i = 0; i < layers.size(); ++i) {
    m.register_parameter(fmt::format("w{}", i), policy.weight(layers[i]).clone().detach(), false);
    m.register_parameter(fmt::format("b{}", i), policy.bias(layers[i]).clone().detach(), false);
  }
  // The normaliser as ObsNormalizer computes it: in double from the float state, then float.
  std::string normalize;
  if (normalizer) {
    const auto d = static_cast<std::int64_t>(normalizer->mean().size());
    const auto as_tensor = [d](const std::vector<double>& v) {
      return torch::from_blob(const_cast<double*>(v.data()), {d}, torch::kFloat64).clone();
    };
    m.register_parameter("obs_mean", as_tensor(normalizer->mean()), false);
    m.register_parameter("obs_std", as_tensor(normalizer->std_dev()), false);
    static_assert(ObsNormalizer::kClip == 10.0, "the clip literal below");
    normalize = "    x = torch.clamp((x.double() - self.obs_mean) / self.obs_std, -10.0, 10.0).float()\n";
  }
  // Inside define() only torch.* functions resolve (no torch.nn.functional).
  const std::string head = policy.discrete()
      ? fmt::format("    i = torch.argmax(a, 1, True)\n"
                    "    return (i.float() * 2.0 - 1.0) * {:.17g}\n", force_max)
      : fmt::format("    return torch.clamp(a, -1.0, 1.0) * {:.17g}\n", force_max);
  m.define(
      "def forward(self, states):\n"
      "    x = states.float()\n" + normalize +
      "    h = torch.tanh(torch.matmul(x, self.w0.t()) + self.b0)\n"
      "    h = torch.tanh(torch.matmul(h, self.w1.t()) + self.b1)\n"
      "    a = torch.matmul(h, self.w2.t()) + self.b2\n" + head);
  m.eval();
  return m;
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
    if (meta.value("format_version", 0) > kPolicyFormatVersion)
      throw UserError(fmt::format("policy file '{}' has format version {} (this nlinkrl reads up to {})", path,
                                  meta.value("format_version", 0), kPolicyFormatVersion));
    model_from_meta(meta);  // validates the model and task now
    test_error_from_meta(meta);
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("policy file '{}': meta.json has a field of the wrong type: {}", path, e.what()));
  }
  return meta;
}

LoadedPolicy load_policy(const std::string& path) {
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
  const int have = policy.meta.value("links", 0);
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
