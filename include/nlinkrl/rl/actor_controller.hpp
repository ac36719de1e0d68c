// The live actor as a deterministic Controller: the Gaussian mean clipped to [-1, 1] times
// f_cart (continuous), or the more probable of -f_cart / +f_cart (discrete). With a
// normaliser the states are normalised with its statistics as they are (frozen: evaluation
// never updates them).
#pragma once

#include "nlinkrl/eval/controller.hpp"
#include "nlinkrl/rl/actor_critic.hpp"
#include "nlinkrl/rl/obs_normalizer.hpp"

namespace nlinkrl {

class ActorController : public Controller {
 public:
  ActorController(const ActorCritic& policy, double force_max, const ObsNormalizer* normalizer = nullptr)
      : policy_(policy), force_max_(force_max), normalizer_(normalizer) {}
  void forces(const Eigen::MatrixXd& states, Eigen::VectorXd& forces) override;

 private:
  const ActorCritic& policy_;
  double force_max_;
  const ObsNormalizer* normalizer_;
  Eigen::MatrixXf obs_, out_;
};

}  // namespace nlinkrl
