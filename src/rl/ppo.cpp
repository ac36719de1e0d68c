#include "nlinkrl/rl/ppo.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace nlinkrl {

PpoLossTerms ppo_loss(const torch::Tensor& log_prob, const torch::Tensor& old_log_prob,
                      torch::Tensor adv, const torch::Tensor& returns, const torch::Tensor& values,
                      const torch::Tensor& entropy, const PpoConfig& c) {
  PpoLossTerms t;
  if (c.normalize_advantage && adv.size(0) > 1) adv = (adv - adv.mean()) / (adv.std() + 1e-8);
  t.ratio = torch::exp(log_prob - old_log_prob);
  const auto surrogate1 = adv * t.ratio;
  const auto surrogate2 = adv * torch::clamp(t.ratio, 1.0 - c.clip_range, 1.0 + c.clip_range);
  t.policy_loss = -torch::min(surrogate1, surrogate2).mean();
  t.value_loss = (returns - values).pow(2).mean();  // plain MSE: no 1/2, no value clipping
  t.entropy_loss = -entropy.mean();
  t.loss = t.policy_loss + c.ent_coef * t.entropy_loss + c.vf_coef * t.value_loss;
  return t;
}

FlatAdam::FlatAdam(std::int64_t size, double lr, double eps)
    : lr_(static_cast<float>(lr)), eps_(static_cast<float>(eps)),
      m_(Eigen::VectorXf::Zero(size)), v_(Eigen::VectorXf::Zero(size)) {}

void FlatAdam::step(float* params, const float* grad) {
  const Eigen::Index n = m_.size();
  Eigen::Map<Eigen::VectorXf> p(params, n);
  Eigen::Map<const Eigen::VectorXf> g(grad, n);
  ++t_;
  m_ = beta1_ * m_ + (1.0f - beta1_) * g;
  v_ = beta2_ * v_ + (1.0f - beta2_) * g.cwiseProduct(g);
  const float bias1 = 1.0f - std::pow(beta1_, static_cast<float>(t_));
  const float bias2 = 1.0f - std::pow(beta2_, static_cast<float>(t_));
  // As torch.optim.Adam: p -= lr / bias1 * m / (sqrt(v) / sqrt(bias2) + eps)
  p.array() -= (lr_ / bias1) * m_.array() / (v_.array().sqrt() / std::sqrt(bias2) + eps_);
}

namespace {

// Advantages normalised per minibatch as SB3: (A - mean) / (unbiased std + 1e-8).
Eigen::ArrayXf normalised(const float* adv, int b, bool normalise) {
  Eigen::ArrayXf a = Eigen::Map<const Eigen::ArrayXf>(adv, b);
  if (!normalise || b < 2) return a;
  const float mean = a.mean();
  const float sd = std::sqrt((a - mean).square().sum() / static_cast<float>(b - 1));
  return (a - mean) / (sd + 1e-8f);
}

}  // namespace

PpoLosses ppo_gradient(const ActorCritic& policy, const Eigen::Ref<const Eigen::MatrixXf>& obs,
                       const float* actions, const float* old_log_prob, const float* advantages,
                       const float* returns, const PpoConfig& c, Eigen::VectorXf& grad) {
  const int B = static_cast<int>(obs.cols());
  const float inv_b = 1.0f / static_cast<float>(B);
  const float eps = static_cast<float>(c.clip_range);
  const float log_sqrt_2pi = 0.5f * std::log(2.0f * static_cast<float>(M_PI));
  ActorCritic::Tape actor, critic;
  policy.forward_train(obs, true, actor);
  policy.forward_train(obs, false, critic);
  const Eigen::ArrayXf adv = normalised(advantages, B, c.normalize_advantage);
  grad.setZero(policy.params().numel());

  // Policy: L_pg = -mean(min(A r, A clip(r))), r = exp(log pi - log pi_old). Where the
  // unclipped term is the minimum, dL/dlog pi = -A r / B; elsewhere the clip makes it 0.
  Eigen::ArrayXf log_prob(B), entropy(B);
  Eigen::MatrixXf d_out(policy.actor_outputs(), B);
  const bool discrete = policy.discrete();
  const float s = policy.log_std(), sigma = std::exp(s);
  Eigen::ArrayXf z(B), p1(B);
  for (int i = 0; i < B; ++i) {
    if (discrete) {
      const float l0 = actor.out(0, i), l1 = actor.out(1, i), mx = std::max(l0, l1);
      const float lse = mx + std::log(std::exp(l0 - mx) + std::exp(l1 - mx));
      p1[i] = std::exp(l1 - lse);
      log_prob[i] = (actions[i] > 0.5f ? l1 : l0) - lse;
      const float p0 = 1.0f - p1[i];
      entropy[i] = -(p0 * (l0 - lse) + p1[i] * (l1 - lse));
    } else {
      z[i] = (actions[i] - actor.out(0, i)) / sigma;
      log_prob[i] = -0.5f * z[i] * z[i] - s - log_sqrt_2pi;
      entropy[i] = 0.5f + log_sqrt_2pi + s;
    }
  }
  const Eigen::ArrayXf old = Eigen::Map<const Eigen::ArrayXf>(old_log_prob, B);
  const Eigen::ArrayXf ratio = (log_prob - old).exp();
  const Eigen::ArrayXf clipped = ratio.min(1.0f + eps).max(1.0f - eps);
  const Eigen::ArrayXf s1 = adv * ratio, s2 = adv * clipped;
  const Eigen::ArrayXf g_logp = (s1 <= s2).select(-adv * ratio * inv_b, 0.0f);
  const float ent = static_cast<float>(c.ent_coef);
  float d_log_std = 0;
  for (int i = 0; i < B; ++i) {
    if (discrete) {
      // dlog pi(a)/dl_j = [j = a] - p_j;  dH/dl_j = -p_j (log p_j + H); L_ent = -mean H.
      const float p[2] = {1.0f - p1[i], p1[i]};
      const int a = actions[i] > 0.5f ? 1 : 0;
      for (int j = 0; j < 2; ++j) {
        const float dH = -p[j] * (std::log(std::max(p[j], 1e-30f)) + entropy[i]);
        d_out(j, i) = g_logp[i] * ((j == a ? 1.0f : 0.0f) - p[j]) - ent * inv_b * dH;
      }
    } else {
      // dlog pi/dmu = z / sigma;  dlog pi/ds = z^2 - 1;  dH/ds = 1.
      d_out(0, i) = g_logp[i] * z[i] / sigma;
      d_log_std += g_logp[i] * (z[i] * z[i] - 1.0f);
    }
  }
  if (!discrete) grad[policy.log_std_offset()] = d_log_std - ent;
  policy.backward(actor, true, d_out, grad.data());

  // Value: L_v = mean((R - V)^2), weighted by vf_coef.
  const Eigen::ArrayXf ret = Eigen::Map<const Eigen::ArrayXf>(returns, B);
  const Eigen::ArrayXf v = critic.out.row(0).transpose().array();
  Eigen::MatrixXf d_v = (-2.0f * static_cast<float>(c.vf_coef) * inv_b * (ret - v)).matrix().transpose();
  policy.backward(critic, false, d_v, grad.data());

  PpoLosses out;
  out.policy_loss = -(s1.min(s2)).mean();
  out.value_loss = (ret - v).square().mean();
  out.entropy = entropy.mean();
  out.loss = out.policy_loss - c.ent_coef * out.entropy + c.vf_coef * out.value_loss;
  const Eigen::ArrayXf log_ratio = log_prob - old;
  out.approx_kl = ((ratio - 1.0f) - log_ratio).mean();
  out.clip_fraction = ((ratio - 1.0f).abs() > eps).cast<float>().mean();
  return out;
}

PpoLosses ppo_gradient_autograd(ActorCritic& policy, const Eigen::Ref<const Eigen::MatrixXf>& obs,
                                const float* actions, const float* old_log_prob, const float* advantages,
                                const float* returns, const PpoConfig& c, Eigen::VectorXf& grad) {
  const int B = static_cast<int>(obs.cols()), D = static_cast<int>(obs.rows());
  Eigen::MatrixXf obs_copy = obs;  // D x B column-major = B x D row-major
  auto vec = [B](const float* p) { return torch::from_blob(const_cast<float*>(p), {B}, torch::kFloat32); };
  const auto x = torch::from_blob(obs_copy.data(), {B, D}, torch::kFloat32);
  const auto ev = policy.evaluate_actions(x, vec(actions).unsqueeze(1));
  const auto t = ppo_loss(ev.log_prob, vec(old_log_prob), vec(advantages), vec(returns), ev.value, ev.entropy, c);
  torch::Tensor& params = policy.params();
  if (params.grad().defined()) params.mutable_grad().zero_();
  t.loss.backward();
  grad = Eigen::Map<const Eigen::VectorXf>(params.grad().data_ptr<float>(), params.numel());
  torch::NoGradGuard no_grad;
  PpoLosses out;
  out.loss = t.loss.item<double>();
  out.policy_loss = t.policy_loss.item<double>();
  out.value_loss = t.value_loss.item<double>();
  out.entropy = -t.entropy_loss.item<double>();
  const auto log_ratio = ev.log_prob - vec(old_log_prob);
  out.approx_kl = ((torch::exp(log_ratio) - 1) - log_ratio).mean().item<double>();
  out.clip_fraction = ((t.ratio - 1).abs() > c.clip_range).to(torch::kFloat32).mean().item<double>();
  return out;
}

Ppo::Ppo(ActorCritic& policy, const PpoConfig& config)
    : policy_(policy), c_(config), adam_(policy.params().numel(), config.learning_rate, config.adam_eps) {}

PpoLosses Ppo::update(const RolloutBuffer& buffer, std::mt19937_64& rng) {
  const int n = buffer.size();
  const int d = policy_.obs_dim();
  // The buffer's n x D row-major observations are D x n columns.
  const Eigen::Map<const Eigen::MatrixXf> all_obs(buffer.obs().data(), d, n);
  float* params = policy_.params().data_ptr<float>();

  PpoLosses out;
  std::vector<int> order(n);
  for (int epoch = 0; epoch < c_.n_epochs; ++epoch) {
    std::iota(order.begin(), order.end(), 0);
    // Fisher-Yates with our own generator: the order is part of the resumable state.
    for (int i = n - 1; i > 0; --i) {
      std::uniform_int_distribution<int> pick(0, i);
      std::swap(order[i], order[pick(rng)]);
    }
    double pg = 0, vf = 0, ent = 0, kl = 0, clip = 0;
    int batches = 0;
    for (int start = 0; start < n; start += c_.batch_size) {
      const int len = std::min(c_.batch_size, n - start);
      mb_obs_.resize(d, len);
      mb_act_.resize(len);
      mb_old_.resize(len);
      mb_adv_.resize(len);
      mb_ret_.resize(len);
      for (int j = 0; j < len; ++j) {
        const int i = order[start + j];
        mb_obs_.col(j) = all_obs.col(i);
        mb_act_[j] = buffer.actions()[i];
        mb_old_[j] = buffer.log_probs()[i];
        mb_adv_[j] = buffer.advantages()[i];
        mb_ret_[j] = buffer.returns()[i];
      }
      const PpoLosses l =
          c_.backend == "torch"
              ? ppo_gradient_autograd(policy_, mb_obs_, mb_act_.data(), mb_old_.data(), mb_adv_.data(),
                                      mb_ret_.data(), c_, grad_)
              : ppo_gradient(policy_, mb_obs_, mb_act_.data(), mb_old_.data(), mb_adv_.data(),
                             mb_ret_.data(), c_, grad_);
      // clip_grad_norm_: scale by max_norm / (||g|| + 1e-6) when that is below 1.
      const double norm = grad_.norm();
      const double coef = c_.max_grad_norm / (norm + 1e-6);
      if (coef < 1.0) grad_ *= static_cast<float>(coef);
      adam_.step(params, grad_.data());
      pg += l.policy_loss;
      vf += l.value_loss;
      ent += l.entropy;
      kl += l.approx_kl;
      clip += l.clip_fraction;
      out.loss = l.loss;  // the last minibatch's: the paper's lambda_l compares this one
      ++batches;
    }
    out.policy_loss = pg / batches;
    out.value_loss = vf / batches;
    out.entropy = ent / batches;
    out.approx_kl = kl / batches;
    out.clip_fraction = clip / batches;
  }
  return out;
}

}  // namespace nlinkrl
