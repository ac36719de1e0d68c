#include "nlinkrl/io/lqr_policy.hpp"

#include <vector>

#include <fmt/format.h>

#include "nlinkrl/io/policy_file.hpp"

namespace nlinkrl {

torch::jit::Module lqr_module(const Eigen::RowVectorXd& K, double force_max) {
  torch::NoGradGuard no_grad;
  torch::jit::Module m("NlinkrlLqr");
  auto k = torch::empty({1, K.size()}, torch::kFloat32);
  for (int i = 0; i < K.size(); ++i) k[0][i] = static_cast<float>(K[i]);
  m.register_buffer("gain", k);
  m.define(fmt::format(
      "def forward(self, states):\n"
      "    x = states.float()\n"
      "    u = torch.matmul(x, self.gain.t()) * -1.0\n"
      "    return torch.clamp(u, -{0:.17g}, {0:.17g})\n",
      force_max));
  m.eval();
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
