// The fast forward of our own policy files: a tanh or ReLU MLP (or a single linear layer) in float,
// batch as columns, in util/fixed_dense's order (the trainer's own: a policy file evaluates
// here exactly as the live network did in its training's evaluations, on every machine). LibTorch's per-op overhead and the generic OpenBLAS kernel it
// gets on this CPU made the TorchScript forward the zone's bottleneck; this computes the same
// function as actor_module() / lqr_module() (same float inputs, float weights; only the
// summation order and tanh's last bits differ from LibTorch's).
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "nlinkrl/eval/controller.hpp"
#include "nlinkrl/util/activation.hpp"

namespace nlinkrl {

struct MlpLayer {
  Eigen::MatrixXf weight;  // out x in
  Eigen::VectorXf bias;    // out
};

// The observation normaliser folded into a policy file, applied to the float inputs first
// (util/normalize_columns.hpp, the trainer's formula: the module's own bits).
struct MlpInputNorm {
  std::vector<double> mean, std_dev;
  double clip = 10.0;
};

// How the last layer's output becomes a force.
struct MlpHead {
  enum class Kind { kClamp, kArgmax } kind = Kind::kClamp;
  // kClamp: one output a, force = clamp(a, -limit, limit) * scale.
  // kArgmax: two logits, force = +scale if the second is larger, else -scale (torch.argmax
  // returns the first of equal values).
  float limit = 1.0f;
  float scale = 1.0f;
};

class MlpController : public Controller {
 public:
  // `activation` after every layer but the last. Throws UserError if the shapes do not chain.
  MlpController(std::vector<MlpLayer> layers, MlpHead head, std::optional<MlpInputNorm> norm = std::nullopt,
                Activation activation = Activation::kTanh);
  void forces(const Eigen::MatrixXd& states, Eigen::VectorXd& forces) override;

  int inputs() const { return static_cast<int>(layers_.front().weight.cols()); }
  const std::vector<MlpLayer>& layers() const { return layers_; }
  const MlpHead& head() const { return head_; }
  const std::optional<MlpInputNorm>& input_norm() const { return norm_; }
  Activation activation() const { return activation_; }

 private:
  std::vector<MlpLayer> layers_;
  MlpHead head_;
  std::optional<MlpInputNorm> norm_;
  Activation activation_;
  Eigen::MatrixXf x_;            // D x B inputs
  std::vector<Eigen::MatrixXf> h_;  // per layer, out x block
  std::vector<std::vector<float>> weights_row_major_;  // the kernels' layout
};

}  // namespace nlinkrl
