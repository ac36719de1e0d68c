// PPO pieces against hand-computed values, and the networks' two paths against each other.
#include <cmath>
#include <random>

#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"
#include <torch/optim/adam.h>

#include "nlinkrl/rl/action_head.hpp"
#include "nlinkrl/rl/actor_critic.hpp"
#include "nlinkrl/rl/ppo.hpp"
#include "nlinkrl/torch/ppo_loss.hpp"
#include "nlinkrl/rl/rollout_buffer.hpp"
#include "nlinkrl/util/random.hpp"

using namespace nlinkrl;

namespace {
void fill(RolloutBuffer& b, const std::vector<double>& rewards, const std::vector<float>& values,
          const std::vector<unsigned char>& starts) {
  for (size_t t = 0; t < rewards.size(); ++t) {
    const float lp = 0;
    b.add(&rewards[t], &starts[t], &values[t], &lp);
  }
}

// The analytic gradient and LibTorch autograd's on one minibatch of 64: the actor's output
// layer scaled by 50 (a non-trivial output and ratios on both sides of the clip), states of
// `obs_scale`, entropy bonus 0.01.
struct GradientPair {
  Eigen::MatrixXf obs;
  PpoLosses analytic, autograd;
  Eigen::VectorXf g_eigen, g_torch;
};
GradientPair gradient_pair(ActorCritic& ac, bool discrete, float obs_scale) {
  {
    torch::NoGradGuard g;
    weight_view(ac, ac.actor_layers().back()).mul_(50);
  }
  const int B = 64;
  std::mt19937_64 rng(2);
  std::normal_distribution<float> n(0.0f, 1.0f);
  GradientPair r;
  r.obs.resize(ac.obs_dim(), B);
  std::vector<float> act(B), old(B), adv(B), ret(B);
  for (int i = 0; i < r.obs.size(); ++i) r.obs.data()[i] = obs_scale * n(rng);
  for (int i = 0; i < B; ++i) {
    act[i] = discrete ? static_cast<float>(i % 2) : n(rng);
    old[i] = (discrete ? -0.7f : -1.2f) + 0.3f * n(rng);
    adv[i] = n(rng);
    ret[i] = n(rng);
  }
  PpoConfig c;
  c.ent_coef = 0.01;
  r.analytic = ppo_gradient(ac, r.obs, act.data(), old.data(), adv.data(), ret.data(), c, r.g_eigen);
  r.autograd = ppo_gradient_autograd(ac, r.obs, act.data(), old.data(), adv.data(), ret.data(), c, r.g_torch);
  return r;
}
}  // namespace

TEST_CASE("GAE matches hand-computed advantages and returns", "[rl][gae]") {
  // gamma = 0.9, lambda = 0.8, rewards 1, values 0.5 0.4 0.3, V(after) = 0.2, not done:
  //   delta_2 = 1 + 0.9*0.2 - 0.3 = 0.88                      A_2 = 0.88
  //   delta_1 = 1 + 0.9*0.3 - 0.4 = 0.87   A_1 = 0.87 + 0.72*0.88   = 1.5036
  //   delta_0 = 1 + 0.9*0.4 - 0.5 = 0.86   A_0 = 0.86 + 0.72*1.5036 = 1.942592
  SECTION("one episode") {
    RolloutBuffer b(3, 1, 1, 1);
    fill(b, {1, 1, 1}, {0.5f, 0.4f, 0.3f}, {1, 0, 0});
    const float last_value = 0.2f;
    const unsigned char last_done = 0;
    b.compute_returns_and_advantages(&last_value, &last_done, 0.9, 0.8);
    CHECK(b.advantages()[2] == Approx(0.88).epsilon(1e-6));
    CHECK(b.advantages()[1] == Approx(1.5036).epsilon(1e-6));
    CHECK(b.advantages()[0] == Approx(1.942592).epsilon(1e-6));
    CHECK(b.returns()[0] == Approx(2.442592).epsilon(1e-6));
  }
  SECTION("an episode boundary cuts the recursion") {
    // Step 2 starts a new episode: step 1 is terminal, delta_1 = 1 - 0.4 = 0.6 = A_1;
    // A_0 = 0.86 + 0.72*0.6 = 1.292.
    RolloutBuffer b(3, 1, 1, 1);
    fill(b, {1, 1, 1}, {0.5f, 0.4f, 0.3f}, {1, 0, 1});
    const float last_value = 0.2f;
    const unsigned char last_done = 1;  // and the last step ended its episode too: A_2 = 1 - 0.3
    b.compute_returns_and_advantages(&last_value, &last_done, 0.9, 0.8);
    CHECK(b.advantages()[2] == Approx(0.7).epsilon(1e-6));
    CHECK(b.advantages()[1] == Approx(0.6).epsilon(1e-6));
    CHECK(b.advantages()[0] == Approx(1.292).epsilon(1e-6));
  }
  SECTION("truncation bootstraps the reward with gamma V(final state)") {
    RolloutBuffer b(2, 1, 1, 1);
    fill(b, {1, 1}, {0.5f, 0.4f}, {1, 0});
    b.bootstrap_truncation(1, 0, 0.9, 2.0f);  // r_1 = 1 + 0.9*2 = 2.8, and done after it
    CHECK(b.rewards()[1] == Approx(2.8f));
    const float last_value = 7.0f;  // must be ignored: the episode ended
    const unsigned char last_done = 1;
    b.compute_returns_and_advantages(&last_value, &last_done, 0.9, 0.8);
    CHECK(b.advantages()[1] == Approx(2.4).epsilon(1e-6));                  // 2.8 - 0.4
    CHECK(b.advantages()[0] == Approx(0.86 + 0.72 * 2.4).epsilon(1e-6));   // 1 + 0.36 - 0.5 = 0.86
    CHECK(b.mean_reward() == Approx(1.0));  // the environment's rewards, not the bootstrapped
  }
}

TEST_CASE("PPO loss terms match hand-computed values", "[rl][ppo]") {
  PpoConfig c;
  c.normalize_advantage = false;
  c.ent_coef = 0.01;
  const auto log_prob = torch::tensor({0.0f, -1.0f});
  const auto old = torch::tensor({0.0f, -0.5f});
  const auto adv = torch::tensor({1.0f, -1.0f});
  const auto returns = torch::tensor({1.0f, 2.0f});
  const auto values = torch::tensor({0.5f, 1.0f});
  const auto entropy = torch::tensor({1.4f, 1.4f});
  // ratio = (1, e^-0.5 = 0.60653); clipped (1, 0.8); min(adv r, adv clip(r)) = (1, -0.8)
  const auto t = ppo_loss(log_prob, old, adv, returns, values, entropy, c);
  CHECK(t.ratio[1].item<double>() == Approx(std::exp(-0.5)));
  CHECK(t.policy_loss.item<double>() == Approx(-0.1));
  CHECK(t.value_loss.item<double>() == Approx(0.625));  // ((0.5)^2 + 1^2) / 2, no 1/2 factor
  CHECK(t.entropy_loss.item<double>() == Approx(-1.4));
  CHECK(t.loss.item<double>() == Approx(-0.1 - 0.014 + 0.3125));
  SECTION("advantages normalised per minibatch (unbiased std, as SB3)") {
    c.normalize_advantage = true;
    // adv -> (1, -1) / sqrt(2): min terms (0.70711, -0.8 * 0.70711) -> loss -(0.70711 - 0.56569) / 2
    const auto n = ppo_loss(log_prob, old, adv, returns, values, entropy, c);
    CHECK(n.policy_loss.item<double>() == Approx(-(1 - 0.8) / std::sqrt(2.0) / 2).epsilon(1e-5));
  }
}

TEST_CASE("Adam on the flat vector follows torch.optim.Adam", "[rl][ppo]") {
  std::vector<float> p{1.0f, -2.0f};
  auto q = torch::tensor({1.0f, -2.0f}).set_requires_grad(true);
  FlatAdam ours(2, 0.1, 1e-5);
  torch::optim::Adam reference({q}, torch::optim::AdamOptions(0.1).eps(1e-5));
  for (int i = 0; i < 5; ++i) {
    const std::vector<float> g{2 * p[0] + 3, 2 * p[1] + 3};  // d/dp (p^2 + 3p)
    ours.step(p.data(), g.data());
    if (q.grad().defined()) q.mutable_grad().zero_();
    (q.pow(2).sum() + 3 * q.sum()).backward();
    reference.step();
  }
  CHECK(p[0] == Approx(q[0].item<float>()).epsilon(1e-5));
  CHECK(p[1] == Approx(q[1].item<float>()).epsilon(1e-5));
  CHECK(std::abs(p[0] - 1.0) > 0.1);  // it moved
}

TEST_CASE("analytic PPO gradients equal LibTorch autograd's", "[rl][ppo]") {
  for (bool discrete : {false, true}) {
    ActorCritic ac(6, 64, discrete, -0.2, 11);
    const auto [obs, a, b, g_eigen, g_torch] = gradient_pair(ac, discrete, 0.2f);
    INFO("discrete = " << discrete);
    CHECK(a.loss == Approx(b.loss).epsilon(1e-4));
    CHECK(a.clip_fraction == Approx(b.clip_fraction));
    CHECK(a.clip_fraction > 0.05);  // the clip is exercised
    CHECK(g_torch.norm() > 1e-3);
    CHECK((g_eigen - g_torch).norm() <= 1e-4 * g_torch.norm());
  }
}

TEST_CASE("actor-critic: Eigen inference equals the LibTorch path, Gaussian log-prob", "[rl][policy]") {
  ActorCritic ac(4, 64, false, -0.3, 7);
  torch::manual_seed(1);
  const auto obs = torch::randn({5, 4}) * 0.1;
  const auto actions = torch::randn({5, 1});
  const auto e = evaluate_actions(ac, obs, actions);
  Eigen::MatrixXf o(4, 5), mean;
  for (int b = 0; b < 5; ++b)
    for (int i = 0; i < 4; ++i) o(i, b) = obs[b][i].item<float>();
  ac.actor_forward(o, mean);
  Eigen::VectorXf v;
  ac.critic_forward(o, v);
  CHECK(ac.log_std() == Approx(-0.3f));
  const double sigma = std::exp(-0.3);
  for (int b = 0; b < 5; ++b) {
    CHECK(e.value[b].item<double>() == Approx(v[b]).margin(1e-6));
    const double a = actions[b][0].item<double>();
    const double expected = -0.5 * std::pow((a - mean(0, b)) / sigma, 2) - std::log(sigma) - 0.5 * std::log(2 * M_PI);
    CHECK(e.log_prob[b].item<double>() == Approx(expected).margin(1e-5));
  }
  CHECK(e.entropy[0].item<double>() == Approx(0.5 + 0.5 * std::log(2 * M_PI) - 0.3).margin(1e-6));
  SECTION("orthogonal init: the same seed gives the same network, another seed another") {
    ActorCritic same(4, 64, false, -0.3, 7), other(4, 64, false, -0.3, 8);
    CHECK(same.params() == ac.params());
    CHECK_FALSE(other.params() == ac.params());
    // Hidden weights are orthogonal with gain sqrt(2): W W^T = 2 I (rows <= cols for layer 2).
    const auto w = weight_view(ac, ac.actor_layers()[1]);
    CHECK(torch::allclose(torch::matmul(w, w.t()), 2 * torch::eye(64), 1e-4, 1e-4));
    // The first layer (64 x 4) has orthonormal columns times sqrt(2); the output row has norm 0.01.
    const auto w0 = weight_view(ac, ac.actor_layers()[0]);
    CHECK(torch::allclose(torch::matmul(w0.t(), w0), 2 * torch::eye(4), 1e-5, 1e-5));
    CHECK(weight_view(ac, ac.actor_layers()[2]).norm().item<double>() == Approx(0.01).epsilon(1e-5));
  }
}

TEST_CASE("the log-probability recorded while sampling is the one the update recomputes", "[rl][policy]") {
  for (bool discrete : {false, true}) {
    INFO("discrete = " << discrete);
    ActorCritic ac(6, 64, discrete, -0.2, 5);
    const int B = 64;
    std::mt19937_64 rng(9);
    std::normal_distribution<float> n(0.0f, 1.0f);
    Eigen::MatrixXf obs(6, B), out;
    std::vector<float> act(B), logp(B), adv(B), ret(B);
    for (int i = 0; i < obs.size(); ++i) obs.data()[i] = 0.3f * n(rng);
    // One column at a time, as the rollout of one copy samples; the update sees all B at once.
    for (int j = 0; j < B; ++j) {
      const Eigen::MatrixXf column = obs.col(j);
      ac.actor_forward(column, out);
      if (discrete) {
        const TwoWayHead head(out(0, 0), out(1, 0));
        const int a = head.sample(uniform01(rng));
        act[j] = static_cast<float>(a);
        logp[j] = head.log_prob(a);
      } else {
        const GaussianHead head(ac.log_std());
        act[j] = head.sample(out(0, 0), standard_normal(rng));
        logp[j] = head.log_prob(head.z(act[j], out(0, 0)));
      }
      adv[j] = n(rng);
      ret[j] = n(rng);
    }
    PpoConfig c;
    Eigen::VectorXf grad;
    const auto same = ppo_gradient(ac, obs, act.data(), logp.data(), adv.data(), ret.data(), c, grad);
    CHECK(same.approx_kl == 0.0);  // every ratio exactly 1
    CHECK(same.clip_fraction == 0.0);
    CHECK(grad.norm() > 1e-4);  // guard: a real update
    // Guard: one recorded log-probability off by a float ulp changes the gradient's bits.
    const Eigen::VectorXf grad_same = grad;
    logp[0] = std::nextafter(logp[0], 0.0f);
    ppo_gradient(ac, obs, act.data(), logp.data(), adv.data(), ret.data(), c, grad);
    CHECK(grad != grad_same);
  }
}

TEST_CASE("analytic PPO gradients equal autograd's for every activation and depth, actor and critic apart",
          "[rl][ppo][network]") {
  // Depths 1..3 each; the critic another depth and width than the actor, so that a layer of
  // one network taken for the other's shows.
  for (Activation act : {Activation::kTanh, Activation::kRelu})
    for (int depth : {1, 2, 3})
      for (bool discrete : {false, true}) {
        const NetworkShape shape{depth, 48, 4 - depth, 80, act};
        INFO(activation_name(act) << ", actor " << depth << " x 48, critic " << 4 - depth << " x 80, discrete "
                                  << discrete);
        ActorCritic ac(6, shape, discrete, -0.2, 11);
        // The layout: D -> 48 (depth times) -> outputs, then D -> 80 (4 - depth times) -> 1, log-std.
        const int outs = discrete ? 2 : 1, cdepth = 4 - depth;
        const long actor_params = (6 * 48 + 48) + (depth - 1) * (48 * 48 + 48) + (48 * outs + outs);
        const long critic_params = (6 * 80 + 80) + (cdepth - 1) * (80 * 80 + 80) + (80 + 1);
        CHECK(static_cast<std::int64_t>(ac.params().size()) == actor_params + critic_params + (discrete ? 0 : 1));
        REQUIRE(ac.actor_layers().size() == static_cast<size_t>(depth + 1));
        REQUIRE(ac.critic_layers().size() == static_cast<size_t>(cdepth + 1));
        const auto [obs, a, b, g_eigen, g_torch] = gradient_pair(ac, discrete, 0.5f);
        CHECK(a.loss == Approx(b.loss).epsilon(1e-4));
        CHECK(a.clip_fraction == Approx(b.clip_fraction));
        CHECK(a.clip_fraction > 0.05);  // the clip is exercised
        CHECK(g_torch.norm() > 1e-3);
        CHECK((g_eigen - g_torch).norm() <= 1e-4 * g_torch.norm());
        // Each network's own part of the gradient agrees too (the critic's is not drowned by the actor's).
        const auto part = [](const Eigen::VectorXf& g, long from, long size) { return g.segment(from, size); };
        CHECK((part(g_eigen, actor_params, critic_params) - part(g_torch, actor_params, critic_params)).norm() <=
              1e-4 * part(g_torch, actor_params, critic_params).norm());
        CHECK(part(g_torch, actor_params, critic_params).norm() > 1e-3);
        if (act == Activation::kRelu) {
          // Guard: ReLU units are really off for some inputs (their gradients are exactly 0).
          ActorCritic::Tape tape;
          ac.forward_train(obs, true, tape);
          CHECK((tape.h[0].array() == 0.0f).count() > tape.h[0].size() / 10);
          CHECK((tape.h[0].array() > 0.0f).count() > tape.h[0].size() / 10);
        }
      }
}

TEST_CASE("every layer of a deeper or ReLU network is orthogonal with SB3's gains, the classic shape unchanged",
          "[rl][policy][network]") {
  const NetworkShape shape{3, 32, 1, 16, Activation::kRelu};
  ActorCritic ac(4, shape, false, 0.0, 7);
  const auto& a = ac.actor_layers();
  const auto& c = ac.critic_layers();
  REQUIRE(a.size() == 4);
  REQUIRE(c.size() == 2);
  // 32 x 4: orthonormal columns x sqrt(2); 32 x 32: W W^T = 2 I; output rows of norm 0.01 (actor), 1 (critic).
  const auto w0 = weight_view(ac, a[0]);
  CHECK(torch::allclose(torch::matmul(w0.t(), w0), 2 * torch::eye(4), 1e-5, 1e-5));
  for (int i : {1, 2}) {
    const auto w = weight_view(ac, a[i]);
    CHECK(torch::allclose(torch::matmul(w, w.t()), 2 * torch::eye(32), 1e-4, 1e-4));
  }
  CHECK(weight_view(ac, a[3]).norm().item<double>() == Approx(0.01).epsilon(1e-5));
  CHECK(weight_view(ac, c[1]).norm().item<double>() == Approx(1.0).epsilon(1e-5));
  // Biases start at 0.
  for (const auto& l : a) CHECK(bias_view(ac, l).abs().max().item<float>() == 0.0f);
  // The classic constructor is the default shape, drawn in the same order: the same bits.
  ActorCritic classic(4, 64, false, 0.0, 7), shaped(4, NetworkShape{}, false, 0.0, 7);
  CHECK(classic.params() == shaped.params());
  CHECK(NetworkShape{}.classic());
  CHECK_FALSE(shape.classic());
  CHECK_FALSE((NetworkShape{2, 64, 2, 32, Activation::kTanh}.classic()));
  CHECK_FALSE((NetworkShape{2, 64, 2, 64, Activation::kRelu}.classic()));
  // The config's shape: widths 0 mean `hidden`.
  PpoConfig p;
  p.hidden = 24;
  p.critic_hidden = 40;
  p.actor_layers = 3;
  p.activation = "relu";
  CHECK(NetworkShape::of(p) == (NetworkShape{3, 24, 2, 40, Activation::kRelu}));
  CHECK(NetworkShape::of(PpoConfig{}) == NetworkShape{});
}
