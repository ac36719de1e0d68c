#include "nlinkrl/rl/actor_critic.hpp"

#include <cmath>
#include <mutex>

namespace nlinkrl {
namespace {

using RowMajorMap = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;

std::vector<ActorCritic::Layer> layout(std::int64_t& offset, int in, int hidden, int out) {
  std::vector<ActorCritic::Layer> layers;
  const int sizes[4] = {in, hidden, hidden, out};
  for (int i = 0; i < 3; ++i) {
    layers.push_back({offset, sizes[i + 1], sizes[i]});
    offset += static_cast<std::int64_t>(sizes[i + 1]) * sizes[i] + sizes[i + 1];
  }
  return layers;
}

}  // namespace

ActorCritic::ActorCritic(int obs_dim, int hidden, bool discrete, double log_std_init, std::uint64_t seed)
    : obs_dim_(obs_dim), hidden_(hidden), discrete_(discrete) {
  std::int64_t offset = 0;
  actor_ = layout(offset, obs_dim, hidden, actor_outputs());
  critic_ = layout(offset, obs_dim, hidden, 1);
  if (!discrete_) log_std_offset_ = offset++;
  params_ = torch::zeros({offset}, torch::kFloat32);

  // Orthogonal init from LibTorch's generator seeded here: the same seed, the same network.
  // That generator is global, so trainings in parallel threads (nlinkrl sweep) take turns.
  static std::mutex global_generator;
  std::lock_guard<std::mutex> lock(global_generator);
  torch::manual_seed(seed);
  torch::NoGradGuard no_grad;
  const double sqrt2 = std::sqrt(2.0);
  auto init = [&](const std::vector<Layer>& layers, double out_gain) {
    for (size_t i = 0; i < layers.size(); ++i) {
      auto w = torch::empty({layers[i].rows, layers[i].cols});
      torch::nn::init::orthogonal_(w, i + 1 < layers.size() ? sqrt2 : out_gain);
      weight(layers[i]).copy_(w);
    }
  };
  init(actor_, 0.01);
  init(critic_, 1.0);
  if (!discrete_) params_[log_std_offset_].fill_(log_std_init);
  params_.set_requires_grad(true);
}

torch::Tensor ActorCritic::weight(const Layer& l) const {
  return params_.narrow(0, l.offset, l.rows * l.cols).view({l.rows, l.cols});
}

torch::Tensor ActorCritic::bias(const Layer& l) const {
  return params_.narrow(0, l.offset + l.rows * l.cols, l.rows);
}

torch::Tensor ActorCritic::mlp(const torch::Tensor& x, const std::vector<Layer>& layers) const {
  torch::Tensor h = x;
  for (size_t i = 0; i < layers.size(); ++i) {
    h = torch::addmm(bias(layers[i]), h, weight(layers[i]).t());
    if (i + 1 < layers.size()) h = torch::tanh(h);
  }
  return h;
}

ActorCritic::Evaluation ActorCritic::evaluate_actions(const torch::Tensor& obs,
                                                      const torch::Tensor& actions) const {
  Evaluation e;
  const torch::Tensor out = mlp(obs, actor_);
  e.value = mlp(obs, critic_).squeeze(1);
  if (discrete_) {
    const torch::Tensor logp_all = torch::log_softmax(out, 1);
    e.log_prob = logp_all.gather(1, actions.to(torch::kLong)).squeeze(1);
    e.entropy = -(logp_all.exp() * logp_all).sum(1);
  } else {
    // log N(a; mu, sigma) = -(a - mu)^2 / (2 sigma^2) - log sigma - log sqrt(2 pi)
    const torch::Tensor log_std = params_.narrow(0, log_std_offset_, 1);
    const double log_sqrt_2pi = 0.5 * std::log(2.0 * M_PI);
    const torch::Tensor z = (actions - out) * torch::exp(-log_std);
    e.log_prob = (-0.5 * z * z - log_std - log_sqrt_2pi).squeeze(1);
    e.entropy = (0.5 + log_sqrt_2pi + log_std).expand({obs.size(0)});
  }
  return e;
}

void ActorCritic::mlp_eigen(const Eigen::Ref<const Eigen::MatrixXf>& x, const std::vector<Layer>& layers,
                            Eigen::MatrixXf& out) const {
  const float* p = params_.data_ptr<float>();
  auto W = [&](const Layer& l) { return RowMajorMap(p + l.offset, l.rows, l.cols); };
  auto b = [&](const Layer& l) {
    return Eigen::Map<const Eigen::VectorXf>(p + l.offset + l.rows * l.cols, l.rows);
  };
  // Bias and tanh as two statements: Eigen 3.4 does not vectorise through a colwise
  // broadcast, and the scalar tanh alone was half of a training's time.
  h1_.noalias() = W(layers[0]) * x;
  h1_.colwise() += b(layers[0]);
  h1_ = h1_.array().tanh();
  h2_.noalias() = W(layers[1]) * h1_;
  h2_.colwise() += b(layers[1]);
  h2_ = h2_.array().tanh();
  out.noalias() = W(layers[2]) * h2_;
  out.colwise() += b(layers[2]);
}

void ActorCritic::actor_forward(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::MatrixXf& out) const {
  mlp_eigen(obs, actor_, out);
}

void ActorCritic::critic_forward(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::VectorXf& value) const {
  mlp_eigen(obs, critic_, value_out_);
  value = value_out_.row(0).transpose();
}

void ActorCritic::forward_train(const Eigen::Ref<const Eigen::MatrixXf>& x, bool actor, Tape& t) const {
  const auto& layers = actor ? actor_ : critic_;
  const float* p = params_.data_ptr<float>();
  auto W = [&](const Layer& l) { return RowMajorMap(p + l.offset, l.rows, l.cols); };
  auto b = [&](const Layer& l) {
    return Eigen::Map<const Eigen::VectorXf>(p + l.offset + l.rows * l.cols, l.rows);
  };
  t.x = x;
  t.h1.noalias() = W(layers[0]) * x;
  t.h1.colwise() += b(layers[0]);  // separate from tanh: see mlp_eigen
  t.h1 = t.h1.array().tanh();
  t.h2.noalias() = W(layers[1]) * t.h1;
  t.h2.colwise() += b(layers[1]);
  t.h2 = t.h2.array().tanh();
  t.out.noalias() = W(layers[2]) * t.h2;
  t.out.colwise() += b(layers[2]);
}

void ActorCritic::backward(const Tape& t, bool actor, const Eigen::MatrixXf& d_out, float* grad) const {
  using RowMajorMut = Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
  const auto& layers = actor ? actor_ : critic_;
  const float* p = params_.data_ptr<float>();
  auto W = [&](const Layer& l) { return RowMajorMap(p + l.offset, l.rows, l.cols); };
  auto dW = [&](const Layer& l) { return RowMajorMut(grad + l.offset, l.rows, l.cols); };
  auto db = [&](const Layer& l) { return Eigen::Map<Eigen::VectorXf>(grad + l.offset + l.rows * l.cols, l.rows); };
  // out = W3 h2 + b3;  h2 = tanh(W2 h1 + b2);  h1 = tanh(W1 x + b1);  tanh' = 1 - tanh^2
  dW(layers[2]).noalias() += d_out * t.h2.transpose();
  db(layers[2]) += d_out.rowwise().sum();
  Eigen::MatrixXf dz2 = (W(layers[2]).transpose() * d_out).array() * (1.0f - t.h2.array().square());
  dW(layers[1]).noalias() += dz2 * t.h1.transpose();
  db(layers[1]) += dz2.rowwise().sum();
  Eigen::MatrixXf dz1 = (W(layers[1]).transpose() * dz2).array() * (1.0f - t.h1.array().square());
  dW(layers[0]).noalias() += dz1 * t.x.transpose();
  db(layers[0]) += dz1.rowwise().sum();
}

float ActorCritic::log_std() const {
  return discrete_ ? 0.0f : params_.data_ptr<float>()[log_std_offset_];
}

}  // namespace nlinkrl
