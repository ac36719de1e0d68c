// An LQR gain's law F = clamp(-K s, +-f_cart) in double precision, a reference controller for
// the tests (the shipped LQR runs as a policy file: io/lqr_policy.hpp).
#pragma once

#include <utility>

#include <Eigen/Core>

#include "nlinkrl/eval/controller.hpp"

namespace nlinkrl {

class LinearController : public Controller {
 public:
  LinearController(Eigen::RowVectorXd K, double force_max) : K_(std::move(K)), fmax_(force_max) {}
  void forces(const Eigen::MatrixXd& states, Eigen::VectorXd& forces) override {
    forces = (-(states * K_.transpose())).array().max(-fmax_).min(fmax_).matrix();
  }

 private:
  Eigen::RowVectorXd K_;
  double fmax_;
};

}  // namespace nlinkrl
