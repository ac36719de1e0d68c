#include "nlinkrl/rl/ppo.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <vector>

#include "nlinkrl/io/torch_plugin.hpp"
#include "nlinkrl/rl/action_head.hpp"
#include "nlinkrl/rl/ppo_schedule.hpp"
#include "nlinkrl/util/fixed_dense.hpp"
#include "nlinkrl/util/fixed_math.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {

namespace {

// Advantages normalised per minibatch as SB3: (A - mean) / (unbiased std + 1e-8).
std::vector<float> normalised(const float* adv, int b, bool normalise) {
  std::vector<float> a(adv, adv + b);
  if (!normalise || b < 2) return a;
  const float mean = static_cast<float>(fixed::sum(adv, b) / b);
  double ss = 0;
  for (int i = 0; i < b; ++i) ss += static_cast<double>((a[i] - mean) * (a[i] - mean));
  const float sd = static_cast<float>(std::sqrt(ss / (b - 1)));
  for (float& x : a) x = (x - mean) / (sd + 1e-8f);
  return a;
}

}  // namespace

PpoLosses ppo_gradient(const ActorCritic& policy, const Eigen::Ref<const Eigen::MatrixXf>& obs,
                       const float* actions, const float* old_log_prob, const float* advantages,
                       const float* returns, const PpoConfig& c, Eigen::VectorXf& grad) {
  const int B = static_cast<int>(obs.cols());
  const float inv_b = 1.0f / static_cast<float>(B);
  const float eps = static_cast<float>(c.clip_range);
  const float ent = static_cast<float>(c.ent_coef);
  ActorCritic::Tape actor, critic;
  policy.forward_train(obs, true, actor);
  policy.forward_train(obs, false, critic);
  const std::vector<float> adv = normalised(advantages, B, c.normalize_advantage);
  grad.setZero(static_cast<Eigen::Index>(policy.params().size()));

  // Policy: L_pg = -mean(min(A r, A clip(r))), r = exp(log pi - log pi_old). Where the
  // unclipped term is the minimum, dL/dlog pi = -A r / B; elsewhere the clip makes it 0.
  const bool discrete = policy.discrete();
  const GaussianHead gauss(policy.log_std());
  Eigen::MatrixXf d_out(policy.actor_outputs(), B);
  double sum_pg = 0, sum_ent = 0, sum_kl = 0, sum_clip = 0, sum_vf = 0;
  float d_log_std = 0;
  for (int i = 0; i < B; ++i) {
    float log_prob, entropy, z = 0;
    const int a = actions[i] > 0.5f ? 1 : 0;
    std::optional<TwoWayHead> head;  // discrete only: built once per sample
    if (discrete) {
      head.emplace(actor.out(0, i), actor.out(1, i));
      log_prob = head->log_prob(a);
      entropy = head->entropy();
    } else {
      z = gauss.z(actions[i], actor.out(0, i));
      log_prob = gauss.log_prob(z);
      entropy = gauss.entropy();
    }
    const float log_ratio = log_prob - old_log_prob[i];
    const float ratio = static_cast<float>(fixed::exp(log_ratio));
    const float clipped = std::max(1.0f - eps, std::min(ratio, 1.0f + eps));
    const float s1 = adv[i] * ratio, s2 = adv[i] * clipped;
    const float g_logp = s1 <= s2 ? -adv[i] * ratio * inv_b : 0.0f;
    if (discrete) {
      for (int j = 0; j < 2; ++j)  // L_ent = -mean H
        d_out(j, i) = g_logp * head->dlogp_dlogit(a, j) - ent * inv_b * head->dentropy_dlogit(j);
    } else {
      d_out(0, i) = g_logp * gauss.dlogp_dmean(z);
      d_log_std += g_logp * GaussianHead::dlogp_dlog_std(z);
    }
    sum_pg += std::min(s1, s2);
    sum_ent += entropy;
    sum_kl += (ratio - 1.0f) - log_ratio;
    sum_clip += std::abs(ratio - 1.0f) > eps ? 1.0 : 0.0;
  }
  if (!discrete) grad[policy.log_std_offset()] = d_log_std - ent;
  policy.backward(actor, true, d_out, grad.data());

  // Value: L_v = mean((R - V)^2), weighted by vf_coef.
  Eigen::MatrixXf d_v(1, B);
  const float dv_scale = -2.0f * static_cast<float>(c.vf_coef) * inv_b;
  for (int i = 0; i < B; ++i) {
    const float err = returns[i] - critic.out(0, i);
    d_v(0, i) = dv_scale * err;
    sum_vf += static_cast<double>(err * err);
  }
  policy.backward(critic, false, d_v, grad.data());

  PpoLosses out;
  out.policy_loss = -sum_pg / B;
  out.value_loss = sum_vf / B;
  out.entropy = sum_ent / B;
  out.loss = out.policy_loss - c.ent_coef * out.entropy + c.vf_coef * out.value_loss;
  out.approx_kl = sum_kl / B;
  out.clip_fraction = sum_clip / B;
  return out;
}

AutogradBatch autograd_layout(const ActorCritic& policy) {
  AutogradBatch b;
  b.params = policy.params().data();
  b.n_params = static_cast<std::int64_t>(policy.params().size());
  for (const auto& l : policy.actor_layers()) b.actor.push_back({l.offset, l.rows, l.cols});
  for (const auto& l : policy.critic_layers()) b.critic.push_back({l.offset, l.rows, l.cols});
  b.log_std_offset = policy.log_std_offset();
  b.discrete = policy.discrete();
  b.activation = policy.shape().activation;
  b.obs_dim = policy.obs_dim();
  return b;
}

PpoLosses ppo_gradient_autograd(ActorCritic& policy, const Eigen::Ref<const Eigen::MatrixXf>& obs,
                                const float* actions, const float* old_log_prob, const float* advantages,
                                const float* returns, const PpoConfig& c, Eigen::VectorXf& grad) {
  const Eigen::MatrixXf obs_copy = obs;  // contiguous D x B columns
  AutogradBatch in = autograd_layout(policy);
  in.batch = static_cast<int>(obs.cols());
  in.obs = obs_copy.data();
  in.actions = actions;
  in.old_log_prob = old_log_prob;
  in.advantages = advantages;
  in.returns = returns;
  in.clip_range = c.clip_range;
  in.ent_coef = c.ent_coef;
  in.vf_coef = c.vf_coef;
  in.normalize_advantage = c.normalize_advantage;
  AutogradResult r;
  torch_plugin().autograd(in, r);
  grad = Eigen::Map<const Eigen::VectorXf>(r.grad.data(), static_cast<Eigen::Index>(r.grad.size()));
  PpoLosses out;
  out.loss = r.loss;
  out.policy_loss = r.policy_loss;
  out.value_loss = r.value_loss;
  out.entropy = r.entropy;
  out.approx_kl = r.approx_kl;
  out.clip_fraction = r.clip_fraction;
  return out;
}

Ppo::Ppo(ActorCritic& policy, const PpoConfig& config)
    : policy_(policy), c_(config), adam_(static_cast<std::int64_t>(policy.params().size()), config.learning_rate, config.adam_eps) {}

PpoLosses Ppo::update(const RolloutBuffer& buffer, std::mt19937_64& rng, double progress_remaining) {
  // This update's learning rate and clip range (constant schedules: the config's own bits).
  PpoConfig c = c_;
  c.clip_range = scheduled(c_.clip_range, c_.clip_schedule, progress_remaining);
  adam_.set_learning_rate(scheduled(c_.learning_rate, c_.lr_schedule, progress_remaining));
  const int n = buffer.size();
  const int d = policy_.obs_dim();
  // The buffer's n x D row-major observations are D x n columns.
  const Eigen::Map<const Eigen::MatrixXf> all_obs(buffer.obs().data(), d, n);
  float* params = policy_.params().data();

  PpoLosses out;
  std::vector<int> order(n);
  for (int epoch = 0; epoch < c_.n_epochs; ++epoch) {
    std::iota(order.begin(), order.end(), 0);
    // Fisher-Yates with our own generator: the order is part of the resumable state.
    for (int i = n - 1; i > 0; --i) {
      std::swap(order[i], order[uniform_index(rng, static_cast<std::uint64_t>(i) + 1)]);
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
          c.backend == Backend::kTorch
              ? ppo_gradient_autograd(policy_, mb_obs_, mb_act_.data(), mb_old_.data(), mb_adv_.data(),
                                      mb_ret_.data(), c, grad_)
              : ppo_gradient(policy_, mb_obs_, mb_act_.data(), mb_old_.data(), mb_adv_.data(),
                             mb_ret_.data(), c, grad_);
      // clip_grad_norm_: scale by max_norm / (||g|| + 1e-6) when that is below 1.
      double norm2 = 0;  // in index order: Eigen's norm() sums in packets of the CPU's width
      for (Eigen::Index i = 0; i < grad_.size(); ++i) norm2 += static_cast<double>(grad_[i]) * grad_[i];
      const double norm = std::sqrt(norm2);
      const double coef = c_.max_grad_norm / (norm + 1e-6);
      if (coef < 1.0) {
        const float scale = static_cast<float>(coef);
        for (Eigen::Index i = 0; i < grad_.size(); ++i) grad_[i] *= scale;
      }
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
