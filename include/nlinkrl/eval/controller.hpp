// A controller maps a batch of states to a batch of cart forces. The live actor during
// training, a TorchScript policy file and the LQR reference are all Controllers, so the
// training-time evaluation, `nlinkrl eval` and `nlinkrl zone` share one code path.
#pragma once

#include <Eigen/Core>

namespace nlinkrl {

class Controller {
 public:
  virtual ~Controller() = default;
  // states: B x (2N+2) (one row per copy, as PendulumBatch stores them);
  // forces: resized to B, in newtons within [-f_cart, f_cart]. Deterministic.
  virtual void forces(const Eigen::MatrixXd& states, Eigen::VectorXd& forces) = 0;
};

}  // namespace nlinkrl
