// An LQR design (eval/lqr.hpp) as a policy file: its module (built by the LibTorch plugin) and meta.json.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "nlinkrl/eval/lqr.hpp"
#include "nlinkrl/io/policy_module.hpp"

namespace nlinkrl {

// TorchScript module "NlinkrlLqr": forward(states[B, D]) = clamp(-states K', +-force_max).
PolicyModuleSpec lqr_module(const Eigen::RowVectorXd& K, double force_max);
// Metadata: policy_meta(model, "lqr", "continuous") plus the design in meta["lqr"].
nlohmann::json lqr_meta(const PendulumModel& model, const LqrWeights& w, const LqrDesign& d);

}  // namespace nlinkrl
