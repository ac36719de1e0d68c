#include "nlinkrl/io/native_policy.hpp"

#include <cmath>
#include <cstdlib>
#include <optional>

#include <fmt/format.h>

#include "nlinkrl/io/policy_archive.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {
namespace {

constexpr char kForce = '\x01';  // where the code has force_max as LibTorch printed it

// The code LibTorch prints for actor_module() (src/torch/policy_module.cpp) with `layers`
// weight layers: its TorchScript compiler's names (h, h0, h1, ...; _0, _1, ...) included.
std::string actor_code(size_t layers, Activation activation, bool normalised, bool discrete) {
  std::string c = "class NlinkrlActor(Module):\n  __parameters__ = [";
  std::vector<std::string> names;
  for (size_t i = 0; i < layers; ++i) {
    names.push_back(fmt::format("w{}", i));
    names.push_back(fmt::format("b{}", i));
  }
  if (normalised) {
    names.push_back("obs_mean");
    names.push_back("obs_std");
  }
  for (const auto& n : names) c += "\"" + n + "\", ";
  c += "]\n  __buffers__ = []\n";
  for (const auto& n : names) c += "  " + n + " : Tensor\n";
  c += "  def forward(self: __torch__.NlinkrlActor,\n    states: Tensor) -> Tensor:\n    x = torch.to(states, 6)\n";
  int t = 0;
  std::string in = "x";
  if (normalised) {
    c += "    _0 = torch.to(x, 7)\n    obs_mean = self.obs_mean\n    _1 = torch.sub(_0, obs_mean)\n"
         "    obs_std = self.obs_std\n    _2 = torch.clamp(torch.div(_1, obs_std), -10., 10.)\n"
         "    x0 = torch.to(_2, 6)\n";
    t = 3;
    in = "x0";
  }
  const char* act = activation == Activation::kRelu ? "relu" : "tanh";
  for (size_t i = 0; i < layers; ++i) {
    c += fmt::format("    w{0} = self.w{0}\n    _{1} = torch.matmul({2}, torch.t(w{0}))\n    b{0} = self.b{0}\n", i, t,
                     in);
    if (i + 1 < layers) {
      const std::string h = i == 0 ? "h" : fmt::format("h{}", i - 1);
      c += fmt::format("    {} = torch.{}(torch.add(_{}, b{}))\n", h, act, t, i);
      in = h;
    } else {
      c += fmt::format("    a = torch.add(_{}, b{})\n", t, i);
    }
    ++t;
  }
  if (discrete)
    c += fmt::format("    i = torch.argmax(a, 1, True)\n    _{0} = torch.sub(torch.mul(torch.to(i, 6), 2.), 1.)\n"
                     "    return torch.mul(_{0}, {1})\n", t, kForce);
  else
    c += fmt::format("    _{0} = torch.mul(torch.clamp(a, -1., 1.), {1})\n    return _{0}\n", t, kForce);
  return c;
}

std::string lqr_code() {
  return fmt::format(
      "class NlinkrlLqr(Module):\n  __parameters__ = []\n  __buffers__ = [\"gain\", ]\n  gain : Tensor\n"
      "  def forward(self: __torch__.NlinkrlLqr,\n    states: Tensor) -> Tensor:\n    x = torch.to(states, 6)\n"
      "    gain = self.gain\n    u = torch.mul(torch.matmul(x, torch.t(gain)), -1.)\n"
      "    return torch.clamp(u, -{0}, {0})\n", kForce);
}

// `code` is `pattern` with each placeholder a number that is exactly force_max.
bool code_matches(const std::string& code, const std::string& pattern, double force_max) {
  size_t c = 0;
  for (size_t p = 0; p < pattern.size(); ++p) {
    if (pattern[p] != kForce) {
      if (c >= code.size() || code[c] != pattern[p]) return false;
      ++c;
      continue;
    }
    const size_t start = c;
    while (c < code.size() && (std::isdigit(static_cast<unsigned char>(code[c])) || code[c] == '.' || code[c] == 'e' ||
                               code[c] == '-' || code[c] == '+'))
      ++c;
    const std::string number = code.substr(start, c - start);
    char* end = nullptr;
    const double v = std::strtod(number.c_str(), &end);
    if (number.empty() || end != number.c_str() + number.size() || v != force_max) return false;
  }
  return c == code.size();
}

Eigen::MatrixXf matrix(const ArchiveTensor& t) {
  const Eigen::Index rows = t.shape.empty() ? 1 : t.shape[0];
  const Eigen::Index cols = t.shape.size() == 2 ? t.shape[1] : 1;  // a bias is one column
  Eigen::MatrixXf m(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r)
    for (Eigen::Index c = 0; c < cols; ++c) m(r, c) = static_cast<float>(t.values[static_cast<size_t>(r * cols + c)]);
  return m;
}

struct Recognised {
  std::vector<MlpLayer> layers;
  MlpHead head;
  std::optional<MlpInputNorm> norm;
  Activation activation = Activation::kTanh;
};

// The fast path of an nlinkrl module, or nullopt with *why.
std::optional<Recognised> recognise(const ArchiveModule& m, const ZipArchive& zip, const nlohmann::json& meta,
                                    std::string& why) {
  const std::string kind = meta.value("kind", ""), action = meta.value("action", "");
  const double fmax = meta.at("task").at("force_max").get<double>();
  Recognised r;
  std::string pattern;
  size_t expected_tensors = 0;
  if (kind == "ppo" && m.class_name == "__torch__.NlinkrlActor") {
    if (const auto net = meta.find("network"); net != meta.end()) {
      const auto name = net->is_object() && net->contains("activation") && net->at("activation").is_string()
                            ? parse_activation(net->at("activation").get<std::string>())
                            : std::nullopt;
      if (!name) {
        why = fmt::format("meta network.activation is not tanh or relu: {}", net->dump());
        return std::nullopt;
      }
      r.activation = *name;
    }
    for (size_t i = 0;; ++i) {
      const auto* w = m.find(fmt::format("w{}", i));
      const auto* b = m.find(fmt::format("b{}", i));
      if (!w || !b) break;
      if (w->float64 || b->float64 || w->shape.size() != 2 || b->shape.size() != 1) {
        why = fmt::format("layer {} is not a float matrix and vector", i);
        return std::nullopt;
      }
      r.layers.push_back({matrix(*w), matrix(*b)});
    }
    if (r.layers.size() < 2) {
      why = fmt::format("kind 'ppo' but {} layers w0,b0.. instead of at least 2", r.layers.size());
      return std::nullopt;
    }
    const auto *mean = m.find("obs_mean"), *sd = m.find("obs_std");
    if (mean || sd) {
      const auto it = meta.find("obs_normalization");
      if (!mean || !sd || it == meta.end() || !it->is_object() || !it->contains("clip") || !it->at("clip").is_number()) {
        why = "an observation normaliser without obs_mean, obs_std and meta obs_normalization.clip";
        return std::nullopt;
      }
      r.norm = MlpInputNorm{mean->values, sd->values, it->at("clip").get<double>()};
    }
    if (action != "continuous" && action != "discrete") {
      why = fmt::format("unknown action scheme '{}'", action);
      return std::nullopt;
    }
    const bool discrete = action == "discrete";
    r.head = {discrete ? MlpHead::Kind::kArgmax : MlpHead::Kind::kClamp, 1.0f, static_cast<float>(fmax)};
    pattern = actor_code(r.layers.size(), r.activation, r.norm.has_value(), discrete);
    expected_tensors = 2 * r.layers.size() + (r.norm ? 2 : 0);
  } else if (kind == "lqr" && m.class_name == "__torch__.NlinkrlLqr") {
    const auto* gain = m.find("gain");
    if (!gain || gain->float64 || gain->shape.size() != 2 || gain->shape[0] != 1) {
      why = "the LQR gain is not one float row";
      return std::nullopt;
    }
    r.layers.push_back({-matrix(*gain), Eigen::VectorXf::Zero(1)});
    r.head = {MlpHead::Kind::kClamp, static_cast<float>(fmax), 1.0f};
    pattern = lqr_code();
    expected_tensors = 1;
  } else {
    why = fmt::format("a module '{}' of kind '{}' is not one nlinkrl writes", m.class_name, kind);
    return std::nullopt;
  }
  if (m.tensors.size() != expected_tensors) {
    why = "the module has attributes nlinkrl does not write";
    return std::nullopt;
  }
  const auto code = zip.read("code/__torch__.py");
  if (!code || !code_matches(*code, pattern, fmax)) {
    why = "its TorchScript code is not the code nlinkrl writes";
    return std::nullopt;
  }
  return r;
}

}  // namespace

NativePolicy read_native_policy(std::string bytes, const std::string& path) {
  const auto corrupt = [&] {
    return UserError(fmt::format("policy file '{}' is not a valid TorchScript file (truncated or corrupt?)", path));
  };
  const std::optional<ZipArchive> zip = ZipArchive::parse(std::move(bytes));
  if (!zip || !zip->has("data.pkl") || !zip->has("version")) throw corrupt();
  NativePolicy out;
  bool truncated = false;
  const std::optional<ArchiveModule> module = read_archive_module(*zip, &out.why_not, &truncated);
  if (truncated)
    throw UserError(fmt::format("policy file '{}' is truncated: a tensor record holds fewer bytes than its shape needs",
                                path));
  if (!module) return out;  // LibTorch's to read
  for (const auto& [name, t] : module->tensors)
    for (double v : t.values)
      if (!std::isfinite(v)) throw UserError(fmt::format("policy file '{}' has non-finite weights in '{}'", path, name));
  if (!zip->has("extra/meta.json"))
    throw UserError(fmt::format("policy file '{}' has no meta.json: not an nlinkrl policy", path));
  const auto meta_text = zip->read("extra/meta.json");
  if (!meta_text) throw corrupt();
  if (meta_text->empty()) throw UserError(fmt::format("policy file '{}' has no meta.json: not an nlinkrl policy", path));
  out.meta = parse_policy_meta(*meta_text, path);
  std::optional<Recognised> r = recognise(*module, *zip, out.meta, out.why_not);
  if (!r) return out;
  const PendulumModel model = model_from_meta(out.meta);
  const auto misfit = [&] {
    return UserError(fmt::format("policy file '{}' does not map [B, {}] states to [B, 1] forces as its "
                                 "metadata ({} links) says", path, model.state_dim(), model.links()));
  };
  const Eigen::Index outputs = r->head.kind == MlpHead::Kind::kArgmax ? 2 : 1;
  if (r->layers.front().weight.cols() != model.state_dim() || r->layers.back().weight.rows() != outputs ||
      (r->norm && (static_cast<Eigen::Index>(r->norm->mean.size()) != model.state_dim() ||
                   r->norm->std_dev.size() != r->norm->mean.size())))
    throw misfit();
  try {
    out.fast = std::make_shared<const MlpController>(std::move(r->layers), r->head, std::move(r->norm), r->activation);
  } catch (const UserError&) {  // layers that do not chain
    throw misfit();
  }
  return out;
}

MlpController mlp_of(const PolicyModuleSpec& m) {
  std::vector<MlpLayer> layers;
  using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  if (m.kind == PolicyModuleSpec::Kind::kLqr) {
    Eigen::MatrixXf gain(1, static_cast<Eigen::Index>(m.gain.size()));
    for (Eigen::Index i = 0; i < gain.cols(); ++i) gain(0, i) = static_cast<float>(m.gain[static_cast<size_t>(i)]);
    layers.push_back({-gain, Eigen::VectorXf::Zero(1)});
    return MlpController(std::move(layers), {MlpHead::Kind::kClamp, static_cast<float>(m.force_max), 1.0f});
  }
  for (const auto& l : m.layers)
    layers.push_back({Eigen::Map<const RowMajor>(l.weight.data(), l.rows, l.cols),
                      Eigen::Map<const Eigen::VectorXf>(l.bias.data(), l.rows)});
  std::optional<MlpInputNorm> norm;
  if (!m.obs_mean.empty()) norm = MlpInputNorm{m.obs_mean, m.obs_std, 10.0};
  return MlpController(std::move(layers),
                       {m.discrete ? MlpHead::Kind::kArgmax : MlpHead::Kind::kClamp, 1.0f, static_cast<float>(m.force_max)},
                       std::move(norm), m.activation);
}

std::string fast_path_description(const MlpController& fast, const std::string& kind) {
  std::string shape = std::to_string(fast.inputs());
  for (const auto& l : fast.layers()) shape += "-" + std::to_string(l.weight.rows());
  if (fast.activation() != Activation::kTanh) shape += std::string(" ") + activation_name(fast.activation());
  return fmt::format("forward: Eigen fast path ({} {}{})", kind, shape, fast.input_norm() ? ", normalised inputs" : "");
}

}  // namespace nlinkrl
