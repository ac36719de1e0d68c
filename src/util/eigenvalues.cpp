#include "nlinkrl/util/eigenvalues.hpp"

#include <Eigen/Eigenvalues>

namespace nlinkrl {

Eigen::VectorXcd eigenvalues(const Eigen::MatrixXd& a) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(a, /*computeEigenvectors=*/false);
  return es.eigenvalues();
}

}  // namespace nlinkrl
