#include "nlinkrl/env/mujoco_xml.hpp"

#include <fmt/format.h>

namespace nlinkrl {

std::string mujoco_xml(const PendulumModel& model) {
  std::string bodies, closing;
  for (int j = 0; j < model.links(); ++j) {
    const auto& l = model.link_params()[j];
    const double inertia_com = l.inertia_joint - l.mass * l.com * l.com;
    bodies += fmt::format(
        "<body name='link{0}' pos='0 0 {1:.17g}'><joint name='hinge{0}' type='hinge' axis='0 1 0'/>"
        "<inertial pos='0 0 {2:.17g}' mass='{3:.17g}' diaginertia='{4:.17g} {4:.17g} {4:.17g}'/>",
        j + 1, j == 0 ? 0.0 : model.link_params()[j - 1].length, l.com, l.mass, inertia_com);
    closing += "</body>";
  }
  return fmt::format(
      "<mujoco model='cart_pendulum'><option timestep='{:.17g}' integrator='RK4' gravity='0 0 -{:.17g}'>"
      "<flag contact='disable'/></option><worldbody><body name='cart'>"
      "<joint name='slider' type='slide' axis='1 0 0'/>"
      "<inertial pos='0 0 0' mass='{:.17g}' diaginertia='0.01 0.01 0.01'/>{}{}</body></worldbody>"
      "<actuator><motor joint='slider' gear='1' ctrllimited='false'/></actuator></mujoco>",
      model.dt() / model.substeps(), model.gravity(), model.cart_mass(), bodies, closing);
}

}  // namespace nlinkrl
