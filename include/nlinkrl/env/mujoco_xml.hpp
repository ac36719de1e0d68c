// The same chain as an MJCF model, for MuJoCo as an independent reference (bench and tests).
// MuJoCo's hinge about +y turns the tip towards +x, so its joint angles are -phi_j.
#pragma once

#include <string>

#include "nlinkrl/env/pendulum_model.hpp"

namespace nlinkrl {

// Cart on a slide joint with a motor, links on hinges, no contacts, RK4 at dt / substeps.
std::string mujoco_xml(const PendulumModel& model);

}  // namespace nlinkrl
