#include "nlinkrl/rl/actor_critic.hpp"

#include <cmath>

#include "nlinkrl/util/fixed_dense.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {
namespace {

std::vector<ActorCritic::Layer> layout(std::int64_t& offset, int in, int hidden, int out) {
  std::vector<ActorCritic::Layer> layers;
  const int sizes[4] = {in, hidden, hidden, out};
  for (int i = 0; i < 3; ++i) {
    layers.push_back({offset, sizes[i + 1], sizes[i]});
    offset += static_cast<std::int64_t>(sizes[i + 1]) * sizes[i] + sizes[i + 1];
  }
  return layers;
}

// W (rows x cols, row-major) = gain * Q, Q with orthonormal columns (rows >= cols) or rows.
// Modified Gram-Schmidt, twice over ("twice is enough"), in double: positive R diagonal, as
// the sign-corrected QR. The Gaussian entries are drawn row by row, as torch draws them.
void orthogonal_init(std::mt19937_64& rng, std::int64_t rows, std::int64_t cols, double gain, float* W) {
  std::vector<double> g(static_cast<size_t>(rows * cols));
  for (double& v : g) v = standard_normal(rng);
  const bool tall = rows >= cols;
  const std::int64_t m = tall ? rows : cols, n = tall ? cols : rows;
  // Vector j (length m): column j of g when tall, else row j.
  auto at = [&](std::vector<double>& a, std::int64_t j, std::int64_t r) -> double& {
    return tall ? a[static_cast<size_t>(r * cols + j)] : a[static_cast<size_t>(j * cols + r)];
  };
  for (std::int64_t j = 0; j < n; ++j) {
    for (int pass = 0; pass < 2; ++pass)
      for (std::int64_t i = 0; i < j; ++i) {
        double dot = 0;
        for (std::int64_t r = 0; r < m; ++r) dot += at(g, i, r) * at(g, j, r);
        for (std::int64_t r = 0; r < m; ++r) at(g, j, r) -= dot * at(g, i, r);
      }
    double norm2 = 0;
    for (std::int64_t r = 0; r < m; ++r) norm2 += at(g, j, r) * at(g, j, r);
    const double inv = 1.0 / std::sqrt(norm2);
    for (std::int64_t r = 0; r < m; ++r) at(g, j, r) *= inv;
  }
  for (size_t i = 0; i < g.size(); ++i) W[i] = static_cast<float>(gain * g[i]);
}

}  // namespace

ActorCritic::ActorCritic(int obs_dim, int hidden, bool discrete, double log_std_init, std::uint64_t seed)
    : obs_dim_(obs_dim), hidden_(hidden), discrete_(discrete) {
  std::int64_t offset = 0;
  actor_ = layout(offset, obs_dim, hidden, actor_outputs());
  critic_ = layout(offset, obs_dim, hidden, 1);
  if (!discrete_) log_std_offset_ = offset++;
  params_ = torch::zeros({offset}, torch::kFloat32);

  // Orthogonal init as torch.nn.init.orthogonal_ (a Gaussian matrix made orthonormal, signs
  // as those of a QR with a positive diagonal), computed here in fixed order: LibTorch's QR runs
  // in LAPACK, whose result depends on the BLAS kernel the CPU gets.
  std::mt19937_64 rng = random_stream(seed, 0);
  float* p = params_.data_ptr<float>();
  const double sqrt2 = std::sqrt(2.0);
  auto init = [&](const std::vector<Layer>& layers, double out_gain) {
    for (size_t i = 0; i < layers.size(); ++i)
      orthogonal_init(rng, layers[i].rows, layers[i].cols, i + 1 < layers.size() ? sqrt2 : out_gain,
                      p + layers[i].offset);
  };
  init(actor_, 0.01);
  init(critic_, 1.0);
  if (!discrete_) p[log_std_offset_] = static_cast<float>(log_std_init);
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
  mlp_forward(x, layers, h1_, h2_, out);
}

void ActorCritic::mlp_forward(const Eigen::Ref<const Eigen::MatrixXf>& x, const std::vector<Layer>& layers,
                              Eigen::MatrixXf& h1, Eigen::MatrixXf& h2, Eigen::MatrixXf& out) const {
  const float* p = params_.data_ptr<float>();
  const int n = static_cast<int>(x.cols());
  auto layer = [&](const Layer& l, const float* in, Eigen::MatrixXf& y, bool activate) {
    y.resize(l.rows, n);
    fixed::affine(p + l.offset, p + l.offset + l.rows * l.cols, static_cast<int>(l.rows),
                  static_cast<int>(l.cols), in, n, y.data());
    if (activate) fixed::tanh_in_place(y.data(), static_cast<size_t>(y.size()));
  };
  // x may be a view with its own column stride: the kernels take contiguous columns.
  if (x.outerStride() != x.rows()) {
    x_copy_ = x;
    layer(layers[0], x_copy_.data(), h1, true);
  } else {
    layer(layers[0], x.data(), h1, true);
  }
  layer(layers[1], h1.data(), h2, true);
  layer(layers[2], h2.data(), out, false);
}

void ActorCritic::actor_forward(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::MatrixXf& out) const {
  mlp_eigen(obs, actor_, out);
}

void ActorCritic::critic_forward(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::VectorXf& value) const {
  mlp_eigen(obs, critic_, value_out_);
  value = value_out_.row(0).transpose();
}

void ActorCritic::forward_train(const Eigen::Ref<const Eigen::MatrixXf>& x, bool actor, Tape& t) const {
  t.x = x;
  mlp_forward(t.x, actor ? actor_ : critic_, t.h1, t.h2, t.out);
}

void ActorCritic::backward(const Tape& t, bool actor, const Eigen::MatrixXf& d_out, float* grad) const {
  const auto& layers = actor ? actor_ : critic_;
  const float* p = params_.data_ptr<float>();
  const int n = static_cast<int>(d_out.cols());
  // out = W3 h2 + b3;  h2 = tanh(W2 h1 + b2);  h1 = tanh(W1 x + b1);  tanh' = 1 - tanh^2
  auto weights_and_bias = [&](const Layer& l, const float* d, const Eigen::MatrixXf& input) {
    fixed::add_outer(d, static_cast<int>(l.rows), input.data(), static_cast<int>(l.cols), n, grad + l.offset);
    fixed::add_row_sums(d, static_cast<int>(l.rows), n, grad + l.offset + l.rows * l.cols);
  };
  auto through = [&](const Layer& l, const float* d, const Eigen::MatrixXf& h, Eigen::MatrixXf& dz) {
    dz.resize(l.cols, n);
    fixed::transposed_product(p + l.offset, static_cast<int>(l.rows), static_cast<int>(l.cols), d, n, dz.data());
    float* z = dz.data();
    const float* hv = h.data();
    for (Eigen::Index i = 0; i < dz.size(); ++i) z[i] *= 1.0f - hv[i] * hv[i];
  };
  weights_and_bias(layers[2], d_out.data(), t.h2);
  through(layers[2], d_out.data(), t.h2, dz2_);
  weights_and_bias(layers[1], dz2_.data(), t.h1);
  through(layers[1], dz2_.data(), t.h1, dz1_);
  weights_and_bias(layers[0], dz1_.data(), t.x);
}

float ActorCritic::log_std() const {
  return discrete_ ? 0.0f : params_.data_ptr<float>()[log_std_offset_];
}

}  // namespace nlinkrl
