// The Eigen fast path of our policy files computes the TorchScript module's forces (within
// float rounding on random states), for every network shape and activation, and leaves zone
// fractions unchanged; other modules fall back.
#include <algorithm>
#include <chrono>
#include <random>
#include <string>

#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"

#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/eval/stability_zone.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/rl/actor_controller.hpp"
#include "nlinkrl/rl/actor_export.hpp"
#include "nlinkrl/rl/obs_normalizer.hpp"
#include "nlinkrl/util/normalize_columns.hpp"
#include "nlinkrl/util/threads.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;

namespace {

std::string model_path(const std::string& name) { return std::string(NLINKRL_SOURCE_DIR) + "/models/" + name; }

// States of several scales: near the upright, zone-sized, and large enough to clamp.
Eigen::MatrixXd random_states(int rows, int dim, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Eigen::MatrixXd s(rows, dim);
  const double scales[] = {0.05, 0.4, 2.0};
  for (int r = 0; r < rows; ++r) {
    std::uniform_real_distribution<double> u(-scales[r % 3], scales[r % 3]);
    for (int c = 0; c < dim; ++c) s(r, c) = u(rng);
  }
  return s;
}

// The same network in double precision from the same float weights and float-rounded inputs:
// the function both paths approximate.
Eigen::VectorXd exact_forces(const MlpController& c, const Eigen::MatrixXd& states) {
  Eigen::MatrixXf x = states.transpose().cast<float>();
  if (c.input_norm()) {  // the normaliser's own float result: the networks' common input
    const auto& n = *c.input_norm();
    normalize_columns(n.mean.data(), n.std_dev.data(), n.clip, x.data(), x.rows(), x.cols());
  }
  Eigen::MatrixXd h = x.cast<double>();
  const auto& layers = c.layers();
  for (size_t i = 0; i < layers.size(); ++i) {
    Eigen::MatrixXd z = layers[i].weight.cast<double>() * h;
    z.colwise() += layers[i].bias.cast<double>();
    if (i + 1 == layers.size()) h = z;
    else if (c.activation() == Activation::kRelu) h = z.cwiseMax(0.0);
    else h = z.array().tanh();
  }
  const MlpHead& head = c.head();
  Eigen::VectorXd f(states.rows());
  for (int k = 0; k < f.size(); ++k)
    f[k] = head.kind == MlpHead::Kind::kArgmax
               ? (h(1, k) > h(0, k) ? head.scale : -head.scale)
               : std::clamp(h(0, k), -double(head.limit), double(head.limit)) * head.scale;
  return f;
}

}  // namespace

TEST_CASE("the fast forward equals the TorchScript forward within float rounding", "[zone][fast]") {
  use_threads(1);
  for (const std::string name : {"ppo_1link.pt", "ppo_2link.pt", "ppo_3link.pt"}) {
    INFO(name);
    const ScriptPolicy p = load_script_policy(model_path(name));
    const int dim = model_from_meta(p.meta).state_dim();
    std::string why;
    auto fast = extract_mlp(p, &why);
    INFO(why);
    REQUIRE(fast != nullptr);
    TorchScriptController ts(p.module);
    // 1000 rows: several of the 256-column blocks and a partial one.
    const Eigen::MatrixXd s = random_states(1000, dim, 17);
    Eigen::VectorXd a, b;
    fast->forces(s, a);
    ts.forces(s, b);
    REQUIRE(a.size() == b.size());
    const Eigen::VectorXd e = exact_forces(*fast, s);
    const double fast_err = (a - e).cwiseAbs().maxCoeff(), ts_err = (b - e).cwiseAbs().maxCoeff();
    const double diff = (a - b).cwiseAbs().maxCoeff();
    WARN(name << ": |fast - torchscript| " << diff << " N, |fast - exact| " << fast_err
              << " N, |torchscript - exact| " << ts_err << " N");
    // 1e-5 N absolute holds for 1 link (12 N); at 40-60 N it is 2-3 float ulps of the force,
    // and TorchScript's own float forward is 2-3e-5 N from the exact one. So: within 1e-6 of
    // f_cart of TorchScript and of the exact function (the fixed-order sums without fused
    // multiply-adds are 3.2e-5 N from it on 3 links, TorchScript 1.9e-5 N).
    const double fmax = p.meta["task"]["force_max"].get<double>();
    CHECK(diff <= std::max(1e-5, 1e-6 * fmax));
    CHECK(fast_err <= std::max(1e-5, 1e-6 * fmax));
    // Both sides of the clamp occur, so the head is exercised too.
    CHECK(a.maxCoeff() == fmax);
    CHECK(a.minCoeff() == -fmax);
  }
  for (const std::string name : {"lqr_1link.pt", "lqr_2link.pt", "lqr_3link.pt"}) {
    INFO(name);
    const ScriptPolicy p = load_script_policy(model_path(name));
    const int dim = model_from_meta(p.meta).state_dim();
    auto fast = extract_mlp(p);
    REQUIRE(fast != nullptr);
    TorchScriptController ts(p.module);
    const Eigen::MatrixXd s = random_states(999, dim, 18);
    Eigen::VectorXd a, b;
    fast->forces(s, a);
    ts.forces(s, b);
    // -K s sums terms of up to |K_i s_i| ~ 1e3 N in float, so the two summation orders may
    // differ by a few float ulps of that sum, not of the (clamped) result.
    const Eigen::VectorXf gain = fast->layers()[0].weight.row(0).transpose();
    for (int r = 0; r < s.rows(); ++r) {
      const double terms = (s.row(r).transpose().cast<float>().cwiseProduct(gain)).cwiseAbs().sum();
      CHECK(std::abs(a[r] - b[r]) <= 1e-5 + 4 * dim * 6e-8 * terms);
    }
  }
}

TEST_CASE("a module that is not what its metadata says takes the TorchScript path", "[zone][fast]") {
  use_threads(1);
  ScriptPolicy p = load_script_policy(model_path("ppo_1link.pt"));
  // Same parameters and metadata, a different forward (no clamp, double the force).
  torch::jit::Module other("NlinkrlActor");
  for (const char* name : {"w0", "b0", "w1", "b1", "w2", "b2"})
    other.register_parameter(name, p.module.attr(name).toTensor(), false);
  p.module = other;
  p.module.define(
      "def forward(self, states):\n"
      "    x = states.float()\n"
      "    h = torch.tanh(torch.matmul(x, self.w0.t()) + self.b0)\n"
      "    h = torch.tanh(torch.matmul(h, self.w1.t()) + self.b1)\n"
      "    return (torch.matmul(h, self.w2.t()) + self.b2) * 24.0\n");
  std::string why;
  CHECK(extract_mlp(p, &why) == nullptr);
  CHECK(why.find("probe") != std::string::npos);
  const PolicyController pc = make_policy_controller(p, ForwardPath::kFast);
  CHECK(pc.path == ForwardPath::kTorchScript);
  // Unknown kinds are not guessed at either.
  ScriptPolicy q = load_script_policy(model_path("ppo_1link.pt"));
  q.meta["kind"] = "other";
  CHECK(make_policy_controller(q, ForwardPath::kFast).path == ForwardPath::kTorchScript);
  CHECK(make_policy_controller(load_script_policy(model_path("ppo_1link.pt")), ForwardPath::kFast).path ==
        ForwardPath::kFast);
}

TEST_CASE("zone fractions are the same on the fast and the TorchScript path", "[zone][fast]") {
  use_threads(1);
  const ScriptPolicy p = load_script_policy(model_path("ppo_2link.pt"));
  const PendulumModel model = model_from_meta(p.meta);
  ZoneSpec spec;
  spec.axis[0] = {"phi1", state_index(model, "phi1"), -0.3, 0.3, 4};
  spec.axis[1] = {"phi2", state_index(model, "phi2"), -0.3, 0.3, 4};
  spec.tests_per_cell = 5;
  spec.seed = 3;
  spec.protocol = EvalProtocol::of(model);
  spec.batch = 32;
  auto a0 = make_policy_controller(p, ForwardPath::kFast), a1 = make_policy_controller(p, ForwardPath::kFast);
  auto t0 = make_policy_controller(p, ForwardPath::kTorchScript),
       t1 = make_policy_controller(p, ForwardPath::kTorchScript, true);
  REQUIRE(a0.path == ForwardPath::kFast);
  const ZoneResult fast = run_zone(model, spec, {a0.controller.get(), a1.controller.get()});
  const ZoneResult ts = run_zone(model, spec, {t0.controller.get(), t1.controller.get()});
  CHECK(fast.passed == ts.passed);
  int passed = 0, failed = 0;
  for (int v : fast.passed) {
    passed += v;
    failed += spec.tests_per_cell - v;
  }
  CHECK(passed > 0);  // the grid crosses the zone's edge: the comparison means something
  CHECK(failed > 0);
}

// Not run by default: `nlinkrl_tests "[.forward-speed]"` prints forces per second of both
// paths for one zone batch (4096 states, one thread), the measurement in docs/zones.md.
TEST_CASE("forward speed of the fast and the TorchScript path", "[.forward-speed]") {
  use_threads(1);
  for (const std::string name : {"ppo_2link.pt", "lqr_2link.pt"}) {
    const ScriptPolicy p = load_script_policy(model_path(name));
    const Eigen::MatrixXd s = random_states(4096, model_from_meta(p.meta).state_dim(), 5);
    for (ForwardPath path : {ForwardPath::kFast, ForwardPath::kTorchScript}) {
      auto pc = make_policy_controller(p, path);
      Eigen::VectorXd f;
      pc.controller->forces(s, f);  // warm-up
      double best = 1e30;
      for (int rep = 0; rep < 7; ++rep) {  // best of 7: the machine is shared
        const auto t0 = std::chrono::steady_clock::now();
        for (int i = 0; i < 20; ++i) pc.controller->forces(s, f);
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 20);
      }
      WARN(name << " " << pc.description << ": " << best * 1e6 << " us per 4096-state batch, "
                << 4096 / best << " forces/s");
    }
  }
}

TEST_CASE("a non-default network exports and fast-forwards: module, fast path and live actor agree",
          "[zone][fast][network]") {
  use_threads(1);
  const TrainConfig two = TrainConfig::defaults(2);
  const PendulumModel model(two.model, two.task);
  const int dim = model.state_dim();
  const double fmax = model.task().force_max;
  const std::string dir = test::fresh_dir("fast", "network", true);
  const NetworkShape shapes[] = {{3, 48, 1, 80, Activation::kRelu}, {1, 24, 2, 64, Activation::kTanh},
                                 {2, 64, 2, 64, Activation::kRelu}};
  for (const NetworkShape& shape : shapes)
    for (const bool normalized : {false, true}) {
      INFO(activation_name(shape.activation) << ", actor " << shape.actor_layers << " x " << shape.actor_hidden
                                             << ", normalised inputs " << normalized);
      ActorCritic policy(dim, shape, false, 0.0, 11);
      ObsNormalizer norm(dim);
      norm.update(random_states(500, dim, 1).transpose().cast<float>());
      const ObsNormalizer* used = normalized ? &norm : nullptr;
      const Eigen::MatrixXd s = random_states(600, dim, 19);
      {  // The output layer scaled and shifted so that the outputs' 10th and 90th percentiles on
         // these states are -1.5 and 1.5: both sides of the clamp, and a wide linear range.
        Eigen::MatrixXf x = s.transpose().cast<float>(), out;
        if (normalized) norm.normalize(x);
        policy.actor_forward(x, out);
        std::vector<float> a(out.data(), out.data() + out.size());
        std::sort(a.begin(), a.end());
        const float q10 = a[a.size() / 10], q90 = a[a.size() * 9 / 10], k = 3.0f / (q90 - q10);
        torch::NoGradGuard g;
        const auto& last = policy.actor_layers().back();
        weight_view(policy, last).mul_(k);
        bias_view(policy, last).sub_(0.5f * (q10 + q90)).mul_(k);
      }
      auto meta = policy_meta(model, "ppo", "continuous");
      if (normalized) record_obs_normalization(meta);
      record_network(meta, policy.shape());
      REQUIRE(meta.contains("network"));
      CHECK(meta["network"]["activation"] == activation_name(shape.activation));
      const std::string path = dir + "/net.pt";
      save_policy(path, actor_module(policy, fmax, used), meta);

      const ScriptPolicy loaded = load_script_policy(path);
      std::string why;
      auto fast = extract_mlp(loaded, &why);
      INFO(why);
      REQUIRE(fast != nullptr);
      CHECK(fast->layers().size() == static_cast<size_t>(shape.actor_layers + 1));
      CHECK(fast->activation() == shape.activation);
      CHECK(fast->input_norm().has_value() == normalized);
      // Raw states in, newtons out, on every path.
      ActorController live(policy, fmax, used);
      TorchScriptController ts(loaded.module);
      Eigen::VectorXd f_fast, f_ts, f_live;
      fast->forces(s, f_fast);
      ts.forces(s, f_ts);
      live.forces(s, f_live);
      const Eigen::VectorXd e = exact_forces(*fast, s);
      const double fast_err = (f_fast - e).cwiseAbs().maxCoeff(), ts_err = (f_ts - e).cwiseAbs().maxCoeff();
      // Unsaturated (ReLU) and rescaled layers round more than the shipped tanh files: each
      // float forward is up to ~1.5e-6 f_cart from the exact function here. The fast path must
      // be as close as TorchScript's own (factor 2), and equal the live actor (the same kernels).
      CHECK(fast_err <= std::max(2 * ts_err, 1e-6 * fmax));
      CHECK((f_fast - f_ts).cwiseAbs().maxCoeff() <= 5e-6 * fmax);
      CHECK((f_fast - f_live).cwiseAbs().maxCoeff() <= 1e-6 * fmax);
      CHECK(f_fast.maxCoeff() == fmax);  // both sides of the clamp: the comparison covers the head
      CHECK(f_fast.minCoeff() == -fmax);
      const std::string description = make_policy_controller(loaded, ForwardPath::kFast).description;
      CHECK_THAT(description, Catch::Contains("Eigen fast path"));
      if (shape.activation == Activation::kRelu) CHECK_THAT(description, Catch::Contains("relu"));

      // The same module with a metadata that names the other activation computes other forces:
      // the probe sees it and the file runs through TorchScript.
      ScriptPolicy wrong = loaded;
      wrong.meta["network"]["activation"] = shape.activation == Activation::kRelu ? "tanh" : "relu";
      CHECK(extract_mlp(wrong, &why) == nullptr);
      CHECK_THAT(why, Catch::Contains("probe"));
      wrong.meta["network"]["activation"] = "sigmoid";
      CHECK(extract_mlp(wrong, &why) == nullptr);
      CHECK_THAT(why, Catch::Contains("network.activation"));
    }
  // The classic shape writes no "network" (its files keep their bytes).
  nlohmann::json meta = nlohmann::json::object();
  record_network(meta, NetworkShape{2, 32, 2, 32, Activation::kTanh});
  CHECK(meta.empty());
}
