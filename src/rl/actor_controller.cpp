#include "nlinkrl/rl/actor_controller.hpp"

#include <algorithm>

namespace nlinkrl {

void ActorController::forces(const Eigen::MatrixXd& states, Eigen::VectorXd& forces) {
  obs_ = states.transpose().cast<float>();  // D x B columns
  if (normalizer_) normalizer_->normalize(obs_);
  policy_.actor_forward(obs_, out_);
  const Eigen::Index b = states.rows();
  forces.resize(b);
  for (Eigen::Index k = 0; k < b; ++k) {
    if (policy_.discrete())
      forces[k] = out_(1, k) > out_(0, k) ? force_max_ : -force_max_;
    else
      forces[k] = std::clamp(static_cast<double>(out_(0, k)), -1.0, 1.0) * force_max_;
  }
}

}  // namespace nlinkrl
