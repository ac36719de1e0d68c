#include "nlinkrl/eval/mlp_controller.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "nlinkrl/util/normalize_columns.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_dense.hpp"

namespace nlinkrl {

namespace {
// Columns per pass: 64 x 256 floats (64 KB) per hidden layer stay in L2 between layers.
constexpr Eigen::Index kBlock = 256;
}  // namespace

MlpController::MlpController(std::vector<MlpLayer> layers, MlpHead head, std::optional<MlpInputNorm> norm,
                             Activation activation)
    : layers_(std::move(layers)), head_(head), norm_(std::move(norm)), activation_(activation) {
  if (layers_.empty()) throw UserError("an MLP controller needs at least one layer");
  if (norm_ && (static_cast<Eigen::Index>(norm_->mean.size()) != inputs() ||
                static_cast<Eigen::Index>(norm_->std_dev.size()) != inputs()))
    throw UserError(fmt::format("MLP input normaliser has {} means and {} deviations for {} inputs", norm_->mean.size(),
                                norm_->std_dev.size(), inputs()));
  for (size_t i = 0; i < layers_.size(); ++i) {
    const auto& l = layers_[i];
    if (l.bias.size() != l.weight.rows() || (i > 0 && l.weight.cols() != layers_[i - 1].weight.rows()))
      throw UserError(fmt::format("MLP layer {} has mismatched shapes", i));
  }
  const Eigen::Index outs = layers_.back().weight.rows();
  if (outs != (head_.kind == MlpHead::Kind::kArgmax ? 2 : 1))
    throw UserError(fmt::format("MLP head expects {} outputs, the last layer has {}",
                                head_.kind == MlpHead::Kind::kArgmax ? 2 : 1, outs));
  h_.resize(layers_.size());
  for (const auto& l : layers_) {
    std::vector<float> w(static_cast<size_t>(l.weight.size()));
    for (Eigen::Index i = 0; i < l.weight.rows(); ++i)
      for (Eigen::Index k = 0; k < l.weight.cols(); ++k) w[i * l.weight.cols() + k] = l.weight(i, k);
    weights_row_major_.push_back(std::move(w));
  }
}

void MlpController::forces(const Eigen::MatrixXd& states, Eigen::VectorXd& forces) {
  const Eigen::Index b = states.rows();
  if (states.cols() != inputs())
    throw UserError(fmt::format("MLP controller takes {} state components, got {}", inputs(), states.cols()));
  x_ = states.transpose().cast<float>();  // the TorchScript module also casts to float first
  if (norm_) normalize_columns(norm_->mean.data(), norm_->std_dev.data(), norm_->clip, x_.data(), x_.rows(), x_.cols());
  forces.resize(b);
  const size_t last = layers_.size() - 1;
  for (Eigen::Index c0 = 0; c0 < b; c0 += kBlock) {
    const Eigen::Index n = std::min(kBlock, b - c0);
    for (size_t i = 0; i <= last; ++i) {
      const auto& l = layers_[i];
      auto& h = h_[i];
      h.resize(l.weight.rows(), n);
      const float* in = i == 0 ? x_.data() + c0 * x_.rows() : h_[i - 1].data();
      fixed::affine(weights_row_major_[i].data(), l.bias.data(), static_cast<int>(l.weight.rows()),
                    static_cast<int>(l.weight.cols()), in, static_cast<int>(n), h.data());
      if (i < last) fixed::activate_in_place(activation_, h.data(), static_cast<size_t>(h.size()));
    }
    const auto& out = h_[last];
    if (head_.kind == MlpHead::Kind::kArgmax) {
      for (Eigen::Index k = 0; k < n; ++k) forces[c0 + k] = out(1, k) > out(0, k) ? head_.scale : -head_.scale;
    } else {
      for (Eigen::Index k = 0; k < n; ++k)
        forces[c0 + k] = static_cast<double>(std::clamp(out(0, k), -head_.limit, head_.limit) * head_.scale);
    }
  }
}

}  // namespace nlinkrl
