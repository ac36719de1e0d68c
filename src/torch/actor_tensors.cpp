#include "nlinkrl/torch/actor_tensors.hpp"

#include <cmath>

#include "nlinkrl/rl/ppo.hpp"
#include "nlinkrl/torch/ppo_loss.hpp"

namespace nlinkrl {

torch::Tensor params_view(ActorCritic& policy) {
  return torch::from_blob(policy.params().data(), {static_cast<std::int64_t>(policy.params().size())},
                          torch::kFloat32);
}

torch::Tensor weight_view(ActorCritic& policy, const ActorCritic::Layer& l) {
  return params_view(policy).narrow(0, l.offset, l.rows * l.cols).view({l.rows, l.cols});
}

torch::Tensor bias_view(ActorCritic& policy, const ActorCritic::Layer& l) {
  return params_view(policy).narrow(0, l.offset + l.rows * l.cols, l.rows);
}

namespace {

torch::Tensor mlp(const torch::Tensor& params, const torch::Tensor& x, const std::vector<AutogradBatch::Layer>& layers,
                  Activation activation) {
  torch::Tensor h = x;
  for (size_t i = 0; i < layers.size(); ++i) {
    const auto& l = layers[i];
    const auto w = params.narrow(0, l.offset, l.rows * l.cols).view({l.rows, l.cols});
    const auto b = params.narrow(0, l.offset + l.rows * l.cols, l.rows);
    h = torch::addmm(b, h, w.t());
    if (i + 1 < layers.size()) h = activation == Activation::kRelu ? torch::relu(h) : torch::tanh(h);
  }
  return h;
}

}  // namespace

ActionEvaluation evaluate_actions(const AutogradBatch& layout, const torch::Tensor& params, const torch::Tensor& obs,
                                  const torch::Tensor& actions) {
  ActionEvaluation e;
  const torch::Tensor out = mlp(params, obs, layout.actor, layout.activation);
  e.value = mlp(params, obs, layout.critic, layout.activation).squeeze(1);
  if (layout.discrete) {
    const torch::Tensor logp_all = torch::log_softmax(out, 1);
    e.log_prob = logp_all.gather(1, actions.to(torch::kLong)).squeeze(1);
    e.entropy = -(logp_all.exp() * logp_all).sum(1);
  } else {
    // log N(a; mu, sigma) = -(a - mu)^2 / (2 sigma^2) - log sigma - log sqrt(2 pi)
    const torch::Tensor log_std = params.narrow(0, layout.log_std_offset, 1);
    const double log_sqrt_2pi = 0.5 * std::log(2.0 * M_PI);
    const torch::Tensor z = (actions - out) * torch::exp(-log_std);
    e.log_prob = (-0.5 * z * z - log_std - log_sqrt_2pi).squeeze(1);
    e.entropy = (0.5 + log_sqrt_2pi + log_std).expand({obs.size(0)});
  }
  return e;
}

ActionEvaluation evaluate_actions(const ActorCritic& policy, const torch::Tensor& obs, const torch::Tensor& actions) {
  const AutogradBatch layout = autograd_layout(policy);
  const auto params = torch::from_blob(const_cast<float*>(policy.params().data()), {layout.n_params}, torch::kFloat32);
  return evaluate_actions(layout, params, obs, actions);
}

PpoLossTerms ppo_loss(const torch::Tensor& log_prob, const torch::Tensor& old_log_prob, torch::Tensor adv,
                      const torch::Tensor& returns, const torch::Tensor& values, const torch::Tensor& entropy,
                      const PpoConfig& c) {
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

void autograd_minibatch(const AutogradBatch& in, AutogradResult& out) {
  const std::int64_t B = in.batch, D = in.obs_dim;
  auto vec = [B](const float* p) { return torch::from_blob(const_cast<float*>(p), {B}, torch::kFloat32); };
  // A leaf of its own (the same values): the caller's parameters stay plain storage.
  const torch::Tensor params =
      torch::from_blob(const_cast<float*>(in.params), {in.n_params}, torch::kFloat32).clone().set_requires_grad(true);
  const auto x = torch::from_blob(const_cast<float*>(in.obs), {B, D}, torch::kFloat32);  // D x B columns = B x D rows
  const auto ev = evaluate_actions(in, params, x, vec(in.actions).unsqueeze(1));
  PpoConfig c;
  c.clip_range = in.clip_range;
  c.ent_coef = in.ent_coef;
  c.vf_coef = in.vf_coef;
  c.normalize_advantage = in.normalize_advantage;
  const auto t = ppo_loss(ev.log_prob, vec(in.old_log_prob), vec(in.advantages), vec(in.returns), ev.value, ev.entropy, c);
  t.loss.backward();
  const torch::Tensor g = params.grad().contiguous();
  out.grad.assign(g.data_ptr<float>(), g.data_ptr<float>() + in.n_params);
  torch::NoGradGuard no_grad;
  out.loss = t.loss.item<double>();
  out.policy_loss = t.policy_loss.item<double>();
  out.value_loss = t.value_loss.item<double>();
  out.entropy = -t.entropy_loss.item<double>();
  const auto log_ratio = ev.log_prob - vec(in.old_log_prob);
  out.approx_kl = ((torch::exp(log_ratio) - 1) - log_ratio).mean().item<double>();
  out.clip_fraction = ((t.ratio - 1).abs() > c.clip_range).to(torch::kFloat32).mean().item<double>();
}

}  // namespace nlinkrl
