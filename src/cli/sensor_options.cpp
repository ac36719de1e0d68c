// --obs-noise, --obs-quantum, --delay, --actuator-lag: the sensors and actuator (eval/
// sensor_actuator.hpp) that eval, zone and animate put between the policy and the cart.
#include <fmt/format.h>

#include "commands.hpp"
#include "nlinkrl/util/parse.hpp"

namespace nlinkrl::cli {

void add_sensor_options(CLI::App& app, SensorFlags& f) {
  app.add_option("--obs-noise", f.noise,
                 "Gaussian observation noise: one sigma for every state component, or 2N+2 comma-separated "
                 "(x, phi1..phiN, xdot, phi1dot..phiNdot; m, rad, m/s, rad/s), >= 0 (default: none)");
  app.add_option("--obs-quantum", f.quantum,
                 "quantisation step of the observed state, e.g. 0.00153398 (an encoder's 2 pi / 4096); 0: off")
      ->capture_default_str();
  app.add_option("--delay", f.delay,
                 "actuation delay in control periods, 0..3: the force computed at step t is applied at t + d "
                 "(0 N before)")
      ->capture_default_str();
  app.add_option("--actuator-lag", f.lag,
                 "first-order actuator time constant tau [s]: applied += min(1, h/tau) (command - applied) "
                 "per step; 0: off")
      ->capture_default_str();
}

SensorActuator sensor_from_flags(const SensorFlags& f, int state_dim) {
  SensorActuator sa;
  if (!f.noise.empty()) sa.noise = parse_double_list(f.noise, "--obs-noise");
  sa.quantum = f.quantum;
  sa.delay = f.delay;
  sa.lag = f.lag;
  sa.validate(state_dim);
  return sa;
}

}  // namespace nlinkrl::cli
