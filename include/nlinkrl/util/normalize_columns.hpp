// The observation normaliser's formula, one loop for the trainer (rl/obs_normalizer) and the
// fast forward of a policy file (eval/mlp_controller), so both give the module's bits.
#pragma once

#include <Eigen/Core>

namespace nlinkrl {

// x[k * dim + i] = float(clamp((double(x) - mean[i]) / std_dev[i], -clip, clip)) for n columns.
void normalize_columns(const double* mean, const double* std_dev, double clip, float* x, Eigen::Index dim,
                       Eigen::Index n);

}  // namespace nlinkrl
