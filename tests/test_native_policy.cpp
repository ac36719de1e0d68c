// The native reader of nlinkrl's own policy files (io/native_policy, io/policy_archive) against
// LibTorch's loader: the same networks, metadata and forces, the same one-line errors, and
// anything else (a hand-edited forward) left to LibTorch.
#include <fstream>
#include <functional>
#include <random>

#include <catch2/catch.hpp>

#include "nlinkrl/io/lqr_policy.hpp"
#include "nlinkrl/io/native_policy.hpp"
#include "nlinkrl/io/policy_archive.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/rl/actor_critic.hpp"
#include "nlinkrl/rl/actor_export.hpp"
#include "nlinkrl/rl/obs_normalizer.hpp"
#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/read_file.hpp"
#include "nlinkrl/util/threads.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;

namespace {

std::string native_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

Eigen::MatrixXd probe_states(int dim) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd s(64, dim);
  for (int r = 0; r < s.rows(); ++r)
    for (int c = 0; c < dim; ++c) s(r, c) = u(rng) * (r % 4 == 0 ? 5.0 : 0.3);
  return s;
}

// Native and LibTorch-side fast paths of one file: the same network, so the same bits.
void check_same_as_libtorch(const std::string& path) {
  const LoadedPolicy native = load_policy(path);
  REQUIRE(native.fast);
  const ScriptPolicy script = load_script_policy(path);
  CHECK(native.meta == script.meta);
  std::string why;
  auto reference = extract_mlp(script, &why);
  REQUIRE(reference);
  const int dim = model_from_meta(native.meta).state_dim();
  const Eigen::MatrixXd s = probe_states(dim);
  Eigen::VectorXd a, b, c;
  PolicyController pc = make_policy_controller(native, ForwardPath::kFast);
  CHECK(pc.path == ForwardPath::kFast);
  CHECK(pc.description == make_policy_controller(script, ForwardPath::kFast).description);
  pc.controller->forces(s, a);
  reference->forces(s, b);
  CHECK(a == b);
  TorchScriptController module(script.module);
  module.forces(s, c);
  CHECK((a - c).cwiseAbs().maxCoeff() <= 1e-5 * native.meta.at("task").at("force_max").get<double>());
}

}  // namespace

TEST_CASE("native reader: the shipped policy files as LibTorch reads them", "[io][native]") {
  use_threads(1);
  for (const char* name : {"ppo_1link.pt", "ppo_2link.pt", "ppo_3link.pt", "robust_3link.pt", "robust_4link.pt",
                           "lqr_1link.pt", "lqr_4link.pt"}) {
    INFO(name);
    check_same_as_libtorch(std::string(NLINKRL_SOURCE_DIR) + "/models/" + name);
  }
}

TEST_CASE("native reader: every network shape nlinkrl writes", "[io][native]") {
  use_threads(1);
  const std::string dir = test::fresh_dir("native", "shapes", true);
  ModelOptions o;
  o.links = 2;
  const PendulumModel model(o);
  const double fmax = 12.5;  // printed by LibTorch as a decimal, not an integer
  struct Case {
    const char* name;
    NetworkShape shape;
    bool discrete, normalised;
  };
  for (const Case& c : {Case{"classic", {}, false, false}, Case{"discrete", {}, true, false},
                        Case{"relu3", {3, 32, 2, 16, Activation::kRelu}, false, false},
                        Case{"norm1", {1, 8, 1, 8, Activation::kTanh}, false, true},
                        Case{"deep12", {12, 4, 1, 4, Activation::kTanh}, true, true}}) {
    INFO(c.name);
    ActorCritic policy(model.state_dim(), c.shape, c.discrete, 0.0, 5);
    weight_view(policy, policy.actor_layers().back()).mul_(100.0f);
    ObsNormalizer norm(model.state_dim());
    Eigen::MatrixXf batch(model.state_dim(), 3);
    for (Eigen::Index i = 0; i < batch.size(); ++i) batch.data()[i] = 0.1f * static_cast<float>(i) - 0.4f;
    norm.update(batch);
    nlohmann::json meta = policy_meta(model, "ppo", c.discrete ? "discrete" : "continuous");
    meta["task"]["force_max"] = fmax;
    record_network(meta, c.shape);
    if (c.normalised) record_obs_normalization(meta);
    const std::string path = dir + "/" + c.name + ".pt";
    save_policy(path, actor_module(policy, fmax, c.normalised ? &norm : nullptr), meta);
    check_same_as_libtorch(path);
  }
  const LqrDesign d = design_lqr(model, LqrWeights{});
  save_policy(dir + "/lqr.pt", lqr_module(d.K, model.task().force_max), lqr_meta(model, LqrWeights{}, d));
  check_same_as_libtorch(dir + "/lqr.pt");
}

TEST_CASE("native reader: a hand-edited forward is left to LibTorch", "[io][native]") {
  use_threads(1);
  const std::string dir = test::fresh_dir("native", "edited", true);
  ScriptPolicy p = load_script_policy(std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt");
  torch::jit::Module other("NlinkrlActor");  // same class, parameters and metadata
  for (const char* name : {"w0", "b0", "w1", "b1", "w2", "b2"})
    other.register_parameter(name, p.module.attr(name).toTensor(), false);
  other.define(
      "def forward(self, states):\n"
      "    x = states.float()\n"
      "    h = torch.tanh(torch.matmul(x, self.w0.t()) + self.b0)\n"
      "    h = torch.tanh(torch.matmul(h, self.w1.t()) + self.b1)\n"
      "    return (torch.matmul(h, self.w2.t()) + self.b2) * 24.0\n");
  save_policy(dir + "/edited.pt", other, p.meta);
  const LoadedPolicy loaded = load_policy(dir + "/edited.pt");
  CHECK_FALSE(loaded.fast);
  CHECK_THAT(loaded.why_not_fast, Catch::Contains("TorchScript code"));
  const PolicyController pc = make_policy_controller(loaded, ForwardPath::kFast);
  CHECK(pc.path == ForwardPath::kTorchScript);
  CHECK_THAT(pc.description, Catch::Contains("probe"));
  // The module's own forces (24 N per unit), not the clamped fast path's.
  Eigen::VectorXd f;
  pc.controller->forces(Eigen::MatrixXd::Constant(1, 4, 3.0), f);
  TorchScriptController module(other);
  Eigen::VectorXd g;
  module.forces(Eigen::MatrixXd::Constant(1, 4, 3.0), g);
  CHECK(f == g);
}

TEST_CASE("native reader: damaged files give LibTorch's one-line errors", "[io][native][errors]") {
  use_threads(1);
  const std::string dir = test::fresh_dir("native", "damaged", true);
  const std::string good = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt";
  const std::string bytes = read_file(good, kMaxPolicyInput);
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir + "/" + name, std::ios::binary) << text;
    return dir + "/" + name;
  };
  CHECK_THAT(native_error([&] { load_policy(dir + "/missing.pt"); }), Catch::Contains("cannot be read"));
  for (const std::string& cut : {bytes.substr(0, bytes.size() / 2), std::string("this is not a zip archive"),
                                 bytes.substr(0, bytes.size() - 30)}) {
    const std::string path = write("cut.pt", cut);
    const std::string native = native_error([&] { load_policy(path); });
    CHECK_THAT(native, Catch::Contains("not a valid TorchScript file"));
    CHECK(native == native_error([&] { load_script_policy(path); }));
  }
  // Non-finite weights, and a network that does not fit its metadata: the same lines.
  ActorCritic policy(4, 64, false, 0.0, 3);
  policy.params()[5] = std::nanf("");
  ModelOptions one;
  const PendulumModel model(one);
  save_policy(dir + "/nan.pt", actor_module(policy, 12.0), policy_meta(model, "ppo", "continuous"));
  CHECK_THAT(native_error([&] { load_policy(dir + "/nan.pt"); }), Catch::Contains("non-finite weights in 'w0'"));
  CHECK(native_error([&] { load_policy(dir + "/nan.pt"); }) == native_error([&] { load_script_policy(dir + "/nan.pt"); }));
  policy.params()[5] = 0.0f;
  ModelOptions two;
  two.links = 2;
  save_policy(dir + "/lying.pt", actor_module(policy, 12.0), policy_meta(PendulumModel(two), "ppo", "continuous"));
  CHECK_THAT(native_error([&] { load_policy(dir + "/lying.pt"); }), Catch::Contains("does not map [B, 6]"));
  CHECK(native_error([&] { load_policy(dir + "/lying.pt"); }) ==
        native_error([&] { load_script_policy(dir + "/lying.pt"); }));
  // A module without meta.json is not an nlinkrl policy.
  torch::jit::Module bare("Bare");
  bare.define("def forward(self, x):\n    return x\n");
  bare.save(dir + "/bare.pt");
  CHECK_THAT(native_error([&] { load_policy(dir + "/bare.pt"); }), Catch::Contains("no meta.json"));
}

TEST_CASE("policy archive: records and the module's tensors", "[io][native]") {
  const std::string bytes = read_file(std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_2link.pt", kMaxPolicyInput);
  const auto zip = ZipArchive::parse(bytes);
  REQUIRE(zip);
  CHECK(zip->has("extra/meta.json"));
  CHECK(zip->read("code/__torch__.py")->find("class NlinkrlActor(Module):") == 0);  // a deflated record
  std::string why;
  const auto m = read_archive_module(*zip, &why, nullptr);
  REQUIRE(m);
  CHECK(m->class_name == "__torch__.NlinkrlActor");
  REQUIRE(m->tensors.size() == 6);
  CHECK(m->tensors[0].first == "w0");
  CHECK(m->tensors[0].second.shape == std::vector<std::int64_t>{64, 6});
  // A flipped byte in a record fails its checksum.
  std::string damaged = bytes;
  damaged[200] ^= 1;  // inside extra/meta.json, the first record
  const auto z2 = ZipArchive::parse(damaged);
  REQUIRE(z2);
  CHECK_FALSE(z2->read("extra/meta.json").has_value());
}

TEST_CASE("native reader: damaged bytes anywhere are a one-line error or a valid policy", "[io][native][errors]") {
  // A deterministic stand-in for tests/fuzz/fuzz_policy_file.cpp in the normal suite.
  const std::string bytes = read_file(std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt", kMaxPolicyInput);
  std::mt19937_64 rng(11);
  int rejected = 0, read = 0;
  for (int k = 0; k < 300; ++k) {
    std::string b = bytes;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int f = 0; f < flips; ++f) b[rng() % b.size()] = static_cast<char>(rng());
    if (k % 3 == 0) b.resize(rng() % b.size());
    try {
      const NativePolicy p = read_native_policy(std::move(b), "mutated.pt");
      ++read;
    } catch (const UserError& e) {
      CHECK(std::string(e.what()).find('\n') == std::string::npos);
      ++rejected;
    }
  }
  CHECK(rejected > 0);
  CHECK(read + rejected == 300);
}
