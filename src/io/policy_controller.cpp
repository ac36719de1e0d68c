#include "nlinkrl/io/policy_controller.hpp"

#include <cmath>
#include <optional>
#include <random>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {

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
double probe_difference(MlpController& fast, const LoadedPolicy& policy, int dim) {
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

std::unique_ptr<MlpController> extract(const LoadedPolicy& p, int dim, std::string& why) {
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

std::unique_ptr<MlpController> extract_mlp(const LoadedPolicy& policy, std::string* why_not) {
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

PolicyController make_policy_controller(const LoadedPolicy& policy, ForwardPath want, bool clone_module) {
  PolicyController pc;
  std::string why = "--torchscript given";
  if (want == ForwardPath::kFast) {
    if (auto fast = extract_mlp(policy, &why)) {
      std::string shape = std::to_string(fast->inputs());
      for (const auto& l : fast->layers()) shape += "-" + std::to_string(l.weight.rows());
      if (fast->activation() != Activation::kTanh) shape += std::string(" ") + activation_name(fast->activation());
      pc.description = fmt::format("forward: Eigen fast path ({} {}{})", policy.meta.value("kind", "?"), shape,
                                   fast->input_norm() ? ", normalised inputs" : "");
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
