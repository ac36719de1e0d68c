#include "nlinkrl/torch/script_policy.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>
#include <random>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <caffe2/serialize/inline_container.h>
#include <torch/csrc/jit/runtime/graph_executor.h>

#include "nlinkrl/io/native_policy.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/rl/obs_normalizer.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/random.hpp"
#include "nlinkrl/util/read_file.hpp"

namespace nlinkrl {
namespace {

torch::jit::Module lqr_script(const PolicyModuleSpec& spec) {
  const auto K = Eigen::Map<const Eigen::RowVectorXd>(spec.gain.data(), static_cast<Eigen::Index>(spec.gain.size()));
  const double force_max = spec.force_max;
  torch::jit::Module m("NlinkrlLqr");
  auto k = torch::empty({1, K.size()}, torch::kFloat32);
  for (int i = 0; i < K.size(); ++i) k[0][i] = static_cast<float>(K[i]);
  m.register_buffer("gain", k);
  m.define(fmt::format(
      "def forward(self, states):\n"
      "    x = states.float()\n"
      "    u = torch.matmul(x, self.gain.t()) * -1.0\n"
      "    return torch.clamp(u, -{0:.17g}, {0:.17g})\n",
      force_max));
  m.eval();
  return m;
}

}  // namespace

torch::jit::Module script_module(const PolicyModuleSpec& spec) {
  torch::NoGradGuard no_grad;
  if (spec.kind == PolicyModuleSpec::Kind::kLqr) return lqr_script(spec);
  torch::jit::Module m("NlinkrlActor");
  const auto& layers = spec.layers;
  const auto floats = [](const std::vector<float>& v, std::vector<std::int64_t> shape) {
    return torch::from_blob(const_cast<float*>(v.data()), shape, torch::kFloat32).clone();
  };
  for (size_t i = 0; i < layers.size(); ++i) {
    m.register_parameter(fmt::format("w{}", i), floats(layers[i].weight, {layers[i].rows, layers[i].cols}), false);
    m.register_parameter(fmt::format("b{}", i), floats(layers[i].bias, {layers[i].rows}), false);
  }
  // The normaliser as ObsNormalizer computes it: in double from the float state, then float.
  std::string normalize;
  if (!spec.obs_mean.empty()) {
    const auto d = static_cast<std::int64_t>(spec.obs_mean.size());
    const auto as_tensor = [d](const std::vector<double>& v) {
      return torch::from_blob(const_cast<double*>(v.data()), {d}, torch::kFloat64).clone();
    };
    m.register_parameter("obs_mean", as_tensor(spec.obs_mean), false);
    m.register_parameter("obs_std", as_tensor(spec.obs_std), false);
    static_assert(ObsNormalizer::kClip == 10.0, "the clip literal below");
    normalize = "    x = torch.clamp((x.double() - self.obs_mean) / self.obs_std, -10.0, 10.0).float()\n";
  }
  const double force_max = spec.force_max;
  // Inside define() only torch.* functions resolve (no torch.nn.functional).
  const std::string head = spec.discrete
      ? fmt::format("    i = torch.argmax(a, 1, True)\n"
                    "    return (i.float() * 2.0 - 1.0) * {:.17g}\n", force_max)
      : fmt::format("    return torch.clamp(a, -1.0, 1.0) * {:.17g}\n", force_max);
  // Hidden layers h = act(h w_i' + b_i), then the output a; for the classic shape exactly the
  // text it always had (the text is part of policy.pt's bytes).
  const char* act = spec.activation == Activation::kRelu ? "torch.relu" : "torch.tanh";
  std::string body;
  const size_t last = layers.size() - 1;
  for (size_t i = 0; i < last; ++i)
    body += fmt::format("    h = {}(torch.matmul({}, self.w{}.t()) + self.b{})\n", act, i == 0 ? "x" : "h", i, i);
  body += fmt::format("    a = torch.matmul(h, self.w{}.t()) + self.b{}\n", last, last);
  m.define(
      "def forward(self, states):\n"
      "    x = states.float()\n" + normalize + body + head);
  m.eval();
  return m;
}

std::string script_bytes(const torch::jit::Module& module, const std::string& meta_text) {
  std::ostringstream bytes(std::ios::binary);
  try {
    module.save(bytes, {{"meta.json", meta_text}});
  } catch (const c10::Error&) {
    throw UserError("LibTorch could not serialise the module");
  }
  return bytes.str();
}

void save_policy(const std::string& path, const torch::jit::Module& module, const nlohmann::json& meta) {
  std::string bytes;
  try {
    bytes = script_bytes(module, meta.dump(2));
  } catch (const UserError&) {
    throw UserError(fmt::format("cannot serialise policy '{}'", path));
  }
  write_file_atomic(path, bytes);
}

namespace {

// Each tensor's record in the zip must hold all of its bytes: LibTorch sizes a storage from
// the pickled shape, not from the record, so a truncated record would be read out of bounds.
// Storages and records are matched by size (largest with largest), which is exact for the
// files nlinkrl writes (one record per parameter).
void check_tensor_records(const std::string& path, const std::string* bytes, const torch::jit::Module& module) {
  std::istringstream in(bytes ? *bytes : std::string(), std::ios::binary);
  std::unique_ptr<caffe2::serialize::PyTorchStreamReader> r =
      bytes ? std::make_unique<caffe2::serialize::PyTorchStreamReader>(&in)
            : std::make_unique<caffe2::serialize::PyTorchStreamReader>(path);
  caffe2::serialize::PyTorchStreamReader& reader = *r;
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

ScriptPolicy load_script_policy(const std::string& path, const std::string* bytes) {
  // Stat, never open, first: a FIFO without a writer would block (and /dev/zero never end).
  if (!bytes) {
    const std::string why = input_problem(path, kMaxPolicyInput);
    if (!why.empty()) throw UserError(fmt::format("policy file '{}' cannot be read: {}", path, why));
    if (!std::ifstream(path).good()) throw UserError(fmt::format("policy file '{}' cannot be read", path));
  }
  ScriptPolicy p;
  torch::jit::ExtraFilesMap extra{{"meta.json", ""}};
  try {
    if (bytes) {
      std::istringstream in(*bytes, std::ios::binary);
      p.module = torch::jit::load(in, c10::nullopt, extra);
    } else {
      p.module = torch::jit::load(path, c10::nullopt, extra);
    }
  } catch (const std::exception&) {
    throw UserError(fmt::format("policy file '{}' is not a valid TorchScript file (truncated or corrupt?)", path));
  }
  try {
    check_tensor_records(path, bytes, p.module);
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

namespace {

Eigen::MatrixXf to_eigen(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kFloat32).contiguous();
  const auto rows = c.size(0);
  const auto cols = c.dim() == 2 ? c.size(1) : 1;  // a bias is one column
  using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  return Eigen::Map<const RowMajor>(c.data_ptr<float>(), rows, cols);
}

std::vector<double> to_doubles(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kFloat64).contiguous().reshape({-1});
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

// Largest |fast - module| over a fixed probe batch: states of several scales, so both the
// linear region and the clamp (or both argmax sides) are exercised.
double probe_difference(MlpController& fast, const ScriptPolicy& policy, int dim) {
  std::mt19937_64 rng(20261213);
  const double scales[] = {0.05, 0.3, 1.0, 5.0};
  Eigen::MatrixXd s(4 * 64, dim);
  for (int r = 0; r < s.rows(); ++r) {
    for (int c = 0; c < dim; ++c) s(r, c) = uniform(rng, -scales[r / 64], scales[r / 64]);
  }
  TorchScriptController ts(policy.module);
  Eigen::VectorXd a, b;
  fast.forces(s, a);
  ts.forces(s, b);
  return (a - b).cwiseAbs().maxCoeff();
}

std::unique_ptr<MlpController> extract(const ScriptPolicy& p, int dim, std::string& why) {
  const std::string kind = p.meta.value("kind", "");
  const std::string action = p.meta.value("action", "");
  const auto fmax = static_cast<float>(p.meta.at("task").at("force_max").get<double>());
  const auto& m = p.module;
  std::vector<MlpLayer> layers;
  MlpHead head;
  std::optional<MlpInputNorm> norm;
  Activation activation = Activation::kTanh;
  if (kind == "ppo") {
    // A folded observation normaliser (actor_module with one): obs_mean, obs_std, clip in meta.
    if (m.hasattr("obs_mean") || m.hasattr("obs_std")) {
      const auto it = p.meta.find("obs_normalization");
      if (!m.hasattr("obs_mean") || !m.hasattr("obs_std") || it == p.meta.end() || !it->is_object() ||
          !it->contains("clip") || !it->at("clip").is_number()) {
        why = "an observation normaliser without obs_mean, obs_std and meta obs_normalization.clip";
        return nullptr;
      }
      norm = MlpInputNorm{to_doubles(m.attr("obs_mean").toTensor()), to_doubles(m.attr("obs_std").toTensor()),
                          it->at("clip").get<double>()};
    }
    // actor_module(): w0,b0 .. wL,bL as parameters, the activation between (meta "network";
    // files without it are tanh), clamp or argmax head.
    if (const auto net = p.meta.find("network"); net != p.meta.end()) {
      const auto name = net->is_object() && net->contains("activation") && net->at("activation").is_string()
                            ? parse_activation(net->at("activation").get<std::string>())
                            : std::nullopt;
      if (!name) {
        why = fmt::format("meta network.activation is not tanh or relu: {}", net->dump());
        return nullptr;
      }
      activation = *name;
    }
    for (int i = 0;; ++i) {
      const std::string w = fmt::format("w{}", i), b = fmt::format("b{}", i);
      if (!m.hasattr(w) || !m.hasattr(b)) break;
      layers.push_back({to_eigen(m.attr(w).toTensor()), to_eigen(m.attr(b).toTensor())});
    }
    if (layers.size() < 2) {
      why = fmt::format("kind 'ppo' but {} layers w0,b0.. instead of at least 2", layers.size());
      return nullptr;
    }
    if (action == "discrete") head = {MlpHead::Kind::kArgmax, 1.0f, fmax};
    else if (action == "continuous") head = {MlpHead::Kind::kClamp, 1.0f, fmax};
    else {
      why = fmt::format("unknown action scheme '{}'", action);
      return nullptr;
    }
  } else if (kind == "lqr") {
    // lqr_module(): clamp(-(states gain'), +-force_max), gain [1, D] a buffer.
    if (!m.hasattr("gain")) {
      why = "kind 'lqr' without a gain";
      return nullptr;
    }
    const Eigen::MatrixXf gain = to_eigen(m.attr("gain").toTensor());
    if (gain.rows() != 1) {
      why = "the LQR gain is not one row";
      return nullptr;
    }
    layers.push_back({-gain, Eigen::VectorXf::Zero(1)});
    head = {MlpHead::Kind::kClamp, fmax, 1.0f};
  } else {
    why = fmt::format("kind '{}' has no fast path", kind);
    return nullptr;
  }
  if (layers.front().weight.cols() != dim) {
    why = fmt::format("network input width {} is not the state size {}", layers.front().weight.cols(), dim);
    return nullptr;
  }
  try {
    return std::make_unique<MlpController>(std::move(layers), head, std::move(norm), activation);
  } catch (const UserError& e) {
    why = e.what();
    return nullptr;
  }
}

}  // namespace

std::unique_ptr<MlpController> extract_mlp(const ScriptPolicy& policy, std::string* why_not) {
  std::string why;
  const int dim = model_from_meta(policy.meta).state_dim();
  auto fast = extract(policy, dim, why);
  if (fast) {
    // The metadata says what the file should be; the probe checks the module really is that
    // (a hand-edited forward falls back instead of silently giving other forces).
    // Two float summation orders differ by a few ulps of the force (ulp(40 N) = 3.8e-6 N);
    // an edited forward differs by far more than 1e-5 of the range.
    const double diff = probe_difference(*fast, policy, dim);
    const double fmax = policy.meta.at("task").at("force_max").get<double>();
    if (!(diff <= 1e-5 * fmax)) {
      why = fmt::format("its forces differ from the module's by {:.3g} N on the probe batch", diff);
      fast.reset();
    }
  }
  if (!fast && why_not) *why_not = why;
  return fast;
}

PolicyController make_policy_controller(const ScriptPolicy& policy, ForwardPath want, bool clone_module) {
  PolicyController pc;
  std::string why = "--torchscript given";
  if (want == ForwardPath::kFast) {
    if (auto fast = extract_mlp(policy, &why)) {
      pc.description = fast_path_description(*fast, policy.meta.value("kind", "?"));
      pc.controller = std::move(fast);
      pc.path = ForwardPath::kFast;
      return pc;
    }
  }
  pc.description = fmt::format("forward: TorchScript module ({})", why);
  pc.controller = std::make_unique<TorchScriptController>(clone_module ? policy.module.clone() : policy.module);
  pc.path = ForwardPath::kTorchScript;
  return pc;
}

}  // namespace nlinkrl
