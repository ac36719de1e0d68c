#include "nlinkrl/io/lqr_policy.hpp"

#include <vector>

#include "nlinkrl/io/policy_file.hpp"

namespace nlinkrl {

PolicyModuleSpec lqr_module(const Eigen::RowVectorXd& K, double force_max) {
  PolicyModuleSpec m;
  m.kind = PolicyModuleSpec::Kind::kLqr;
  m.force_max = force_max;
  m.gain.assign(K.data(), K.data() + K.size());
  return m;
}

nlohmann::json lqr_meta(const PendulumModel& model, const LqrWeights& w, const LqrDesign& d) {
  nlohmann::json meta = policy_meta(model, "lqr", "continuous");
  std::vector<double> q(d.Q.rows()), k(d.K.size());
  for (int i = 0; i < d.Q.rows(); ++i) q[i] = d.Q(i, i);
  for (int i = 0; i < d.K.size(); ++i) k[i] = d.K[i];
  meta["lqr"] = {{"Q_diag", q},
                 {"R", d.R},
                 {"q_pos", w.q_pos},
                 {"q_vel", w.q_vel},
                 {"h", model.dt()},
                 {"discretisation", "zero-order hold"},
                 {"K", k},
                 {"law", "F = clamp(-K s, -f_cart, f_cart)"},
                 {"riccati_iterations", d.iterations},
                 {"closed_loop_spectral_radius", d.spectral_radius}};
  return meta;
}

}  // namespace nlinkrl
