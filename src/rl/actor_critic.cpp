#include "nlinkrl/rl/actor_critic.hpp"

#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_dense.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {
namespace {

// in -> width (depth times) -> out; offsets advance through params.
std::vector<ActorCritic::Layer> layout(std::int64_t& offset, int in, int depth, int width, int out) {
  std::vector<ActorCritic::Layer> layers;
  for (int i = 0; i <= depth; ++i) {
    const int rows = i < depth ? width : out, cols = i == 0 ? in : width;
    layers.push_back({offset, rows, cols});
    offset += static_cast<std::int64_t>(rows) * cols + rows;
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

NetworkShape NetworkShape::of(const PpoConfig& c) {
  const auto activation = parse_activation(c.activation);
  if (!activation) throw UserError(fmt::format("ppo.activation must be tanh or relu, got '{}'", c.activation));
  return {c.actor_layers, c.actor_width(), c.critic_layers, c.critic_width(), *activation};
}

bool NetworkShape::classic() const {
  return actor_layers == 2 && critic_layers == 2 && actor_hidden == critic_hidden && activation == Activation::kTanh;
}

bool NetworkShape::operator==(const NetworkShape& o) const {
  return actor_layers == o.actor_layers && actor_hidden == o.actor_hidden && critic_layers == o.critic_layers &&
         critic_hidden == o.critic_hidden && activation == o.activation;
}

ActorCritic::ActorCritic(int obs_dim, int hidden, bool discrete, double log_std_init, std::uint64_t seed)
    : ActorCritic(obs_dim, NetworkShape{2, hidden, 2, hidden, Activation::kTanh}, discrete, log_std_init, seed) {}

ActorCritic::ActorCritic(int obs_dim, const NetworkShape& shape, bool discrete, double log_std_init,
                         std::uint64_t seed)
    : obs_dim_(obs_dim), shape_(shape), discrete_(discrete) {
  std::int64_t offset = 0;
  actor_ = layout(offset, obs_dim, shape.actor_layers, shape.actor_hidden, actor_outputs());
  critic_ = layout(offset, obs_dim, shape.critic_layers, shape.critic_hidden, 1);
  if (!discrete_) log_std_offset_ = offset++;
  params_.assign(static_cast<size_t>(offset), 0.0f);

  // Orthogonal init as torch.nn.init.orthogonal_ (a Gaussian matrix made orthonormal, signs
  // as those of a QR with a positive diagonal), computed here in fixed order: LibTorch's QR runs
  // in LAPACK, whose result depends on the BLAS kernel the CPU gets.
  std::mt19937_64 rng = random_stream(seed, 0);
  float* p = params_.data();
  const double sqrt2 = std::sqrt(2.0);
  auto init = [&](const std::vector<Layer>& layers, double out_gain) {
    for (size_t i = 0; i < layers.size(); ++i)
      orthogonal_init(rng, layers[i].rows, layers[i].cols, i + 1 < layers.size() ? sqrt2 : out_gain,
                      p + layers[i].offset);
  };
  init(actor_, 0.01);
  init(critic_, 1.0);
  if (!discrete_) p[log_std_offset_] = static_cast<float>(log_std_init);
}

void ActorCritic::mlp_forward(const Eigen::Ref<const Eigen::MatrixXf>& x, const std::vector<Layer>& layers,
                              std::vector<Eigen::MatrixXf>& h, Eigen::MatrixXf& out) const {
  const float* p = params_.data();
  const int n = static_cast<int>(x.cols());
  h.resize(layers.size() - 1);
  // x may be a view with its own column stride: the kernels take contiguous columns.
  const float* in = x.data();
  if (x.outerStride() != x.rows()) {
    x_copy_ = x;
    in = x_copy_.data();
  }
  for (size_t i = 0; i < layers.size(); ++i) {
    const Layer& l = layers[i];
    const bool hidden = i + 1 < layers.size();
    Eigen::MatrixXf& y = hidden ? h[i] : out;
    y.resize(l.rows, n);
    fixed::affine(p + l.offset, p + l.offset + l.rows * l.cols, static_cast<int>(l.rows),
                  static_cast<int>(l.cols), in, n, y.data());
    if (hidden) fixed::activate_in_place(shape_.activation, y.data(), static_cast<size_t>(y.size()));
    in = y.data();
  }
}

void ActorCritic::actor_forward(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::MatrixXf& out) const {
  mlp_forward(obs, actor_, h_, out);
}

void ActorCritic::critic_forward(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::VectorXf& value) const {
  mlp_forward(obs, critic_, h_, value_out_);
  value = value_out_.row(0).transpose();
}

void ActorCritic::forward_train(const Eigen::Ref<const Eigen::MatrixXf>& x, bool actor, Tape& t) const {
  t.x = x;
  mlp_forward(t.x, actor ? actor_ : critic_, t.h, t.out);
}

void ActorCritic::backward(const Tape& t, bool actor, const Eigen::MatrixXf& d_out, float* grad) const {
  const auto& layers = actor ? actor_ : critic_;
  const float* p = params_.data();
  const int n = static_cast<int>(d_out.cols());
  // Layer i: y_i = W_i h_{i-1} + b_i (h_{-1} = x), h_i = act(y_i) but for the last; from the
  // output down: dW_i += d_i h_{i-1}^T, db_i += d_i, d_{i-1} = (W_i^T d_i) * act'(y_{i-1}).
  dz_.resize(layers.size());
  const float* d = d_out.data();
  for (size_t i = layers.size(); i-- > 0;) {
    const Layer& l = layers[i];
    const Eigen::MatrixXf& input = i == 0 ? t.x : t.h[i - 1];
    fixed::add_outer(d, static_cast<int>(l.rows), input.data(), static_cast<int>(l.cols), n, grad + l.offset);
    fixed::add_row_sums(d, static_cast<int>(l.rows), n, grad + l.offset + l.rows * l.cols);
    if (i == 0) break;
    Eigen::MatrixXf& dz = dz_[i];
    dz.resize(l.cols, n);
    fixed::transposed_product(p + l.offset, static_cast<int>(l.rows), static_cast<int>(l.cols), d, n, dz.data());
    fixed::times_derivative(shape_.activation, input.data(), dz.data(), static_cast<size_t>(dz.size()));
    d = dz.data();
  }
}

float ActorCritic::log_std() const {
  return discrete_ ? 0.0f : params_[static_cast<size_t>(log_std_offset_)];
}

}  // namespace nlinkrl
