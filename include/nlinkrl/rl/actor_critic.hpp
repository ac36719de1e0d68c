// Separate actor and critic MLPs (by default 2 x hidden, tanh; ppo.actor_layers,
// actor_hidden, critic_layers, critic_hidden and activation choose others), orthogonal init
// as in Stable-Baselines3 (computed in fixed order, as are the forward and backward:
// util/fixed_dense.hpp): gain sqrt(2) on hidden layers, 0.01 on the actor's output, 1 on the
// critic's. Continuous: diagonal Gaussian with a state-independent log-std; discrete:
// two-way categorical (-f, +f).
//
// All weights live in ONE flat float vector (`params`): the optimiser works on one array
// instead of 13, and the forward and backward read it through the fixed-order kernels. It is
// plain storage, not a LibTorch tensor: only the LibTorch plugin (autograd backend, export
// checks) views it as one (torch/actor_tensors.hpp), so a training never needs LibTorch to run.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "nlinkrl/rl/ppo_config.hpp"
#include "nlinkrl/util/activation.hpp"

namespace nlinkrl {

// Depth (hidden layers) and width of each network, and the activation of their hidden layers.
struct NetworkShape {
  int actor_layers = 2, actor_hidden = 64;
  int critic_layers = 2, critic_hidden = 64;
  Activation activation = Activation::kTanh;

  static NetworkShape of(const PpoConfig& c);  // c validated (TrainConfig::validate)
  // The shape every policy had before the options: 2 layers each, one width, tanh. Policy
  // files of this shape carry no "network" metadata (their bytes stay as they were).
  bool classic() const;
  bool operator==(const NetworkShape& o) const;
};

class ActorCritic {
 public:
  ActorCritic(int obs_dim, const NetworkShape& shape, bool discrete, double log_std_init, std::uint64_t seed);
  // 2 x hidden tanh, actor and critic.
  ActorCritic(int obs_dim, int hidden, bool discrete, double log_std_init, std::uint64_t seed);

  int obs_dim() const { return obs_dim_; }
  const NetworkShape& shape() const { return shape_; }
  bool discrete() const { return discrete_; }
  int actor_outputs() const { return discrete_ ? 2 : 1; }
  std::vector<float>& params() { return params_; }
  const std::vector<float>& params() const { return params_; }

  // Inference path: obs as D x B float columns.
  // Actor output: Gaussian mean (continuous) or the two logits (discrete), outputs x B.
  void actor_forward(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::MatrixXf& out) const;
  void critic_forward(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::VectorXf& value) const;
  float log_std() const;

  // Analytic backpropagation through one MLP (the update's fast path; tests compare it with
  // LibTorch's autograd). forward_train keeps the activations, backward accumulates
  // d loss / d params into grad (flat, same layout as params) from d loss / d output.
  struct Tape {
    Eigen::MatrixXf x;
    std::vector<Eigen::MatrixXf> h;  // each hidden layer's output
    Eigen::MatrixXf out;
  };
  void forward_train(const Eigen::Ref<const Eigen::MatrixXf>& x, bool actor, Tape& tape) const;
  void backward(const Tape& tape, bool actor, const Eigen::MatrixXf& d_out, float* grad) const;
  std::int64_t log_std_offset() const { return log_std_offset_; }

  // Where each layer is in params: weight [rows, cols] row-major, then bias [rows].
  struct Layer {
    std::int64_t offset, rows, cols;
  };
  const std::vector<Layer>& actor_layers() const { return actor_; }
  const std::vector<Layer>& critic_layers() const { return critic_; }

 private:
  // The forward in util/fixed_dense's order: the same bits for a column alone or in a batch.
  void mlp_forward(const Eigen::Ref<const Eigen::MatrixXf>& x, const std::vector<Layer>& layers,
                   std::vector<Eigen::MatrixXf>& h, Eigen::MatrixXf& out) const;

  int obs_dim_;
  NetworkShape shape_;
  bool discrete_;
  std::vector<Layer> actor_, critic_;
  std::int64_t log_std_offset_ = -1;
  std::vector<float> params_;
  mutable std::vector<Eigen::MatrixXf> h_, dz_;  // scratch
  mutable Eigen::MatrixXf value_out_, x_copy_;
};

}  // namespace nlinkrl
