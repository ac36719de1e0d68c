#include "nlinkrl/rl/actor_controller.hpp"

#include "nlinkrl/rl/action_head.hpp"

namespace nlinkrl {

void ActorController::forces(const Eigen::MatrixXd& states, Eigen::VectorXd& forces) {
  obs_ = states.transpose().cast<float>();  // D x B columns
  if (normalizer_) normalizer_->normalize(obs_);
  policy_.actor_forward(obs_, out_);
  const Eigen::Index b = states.rows();
  forces.resize(b);
  for (Eigen::Index k = 0; k < b; ++k) {
    forces[k] = policy_.discrete() ? TwoWayHead::force(TwoWayHead::mode(out_(0, k), out_(1, k)), force_max_)
                                   : GaussianHead::force(out_(0, k), force_max_);
  }
}

}  // namespace nlinkrl
