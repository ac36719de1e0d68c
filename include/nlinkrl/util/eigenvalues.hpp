// The eigenvalues of a real square matrix (Eigen's EigenSolver, eigenvalues only).
// One file instantiates the solver: it costs ~18 s of compile time in every file that does.
#pragma once

#include <Eigen/Core>

namespace nlinkrl {

Eigen::VectorXcd eigenvalues(const Eigen::MatrixXd& a);

}  // namespace nlinkrl
