// The model's and the task's values by name: the one list that config files ([model], [task])
// and policy metadata (meta.json "model", "task") are read and written by, in this order.
//   visit(key, member, in_config, since_v2): in_config = false for values a config file does
//   not set (the RL step h is the paper's 0.02 s); since_v2 = true for values that policy
//   files of format version 1 lack (a reader then keeps the default: the behaviour of v1).
#pragma once

#include "nlinkrl/env/pendulum_model.hpp"

namespace nlinkrl {

template <class Options, class Visit>  // Options: ModelOptions or const ModelOptions
void visit_model_fields(Options& o, Visit&& visit) {
  visit("links", o.links, true, false);
  visit("cart_mass", o.cart_mass, true, false);
  visit("link_mass", o.link_mass, true, false);
  visit("link_length", o.link_length, true, false);
  visit("gravity", o.gravity, true, false);
  visit("length_scale", o.length_scale, true, false);
  visit("mass_scale", o.mass_scale, true, false);
  visit("friction", o.friction, true, false);
  visit("friction_eps", o.friction_eps, true, false);
  visit("friction_law", o.friction_law, true, true);
  visit("substeps", o.substeps, true, false);
  visit("integrator", o.integrator, true, true);
  visit("rho_inf", o.rho_inf, true, true);
  visit("link_inertia", o.link_inertia, true, true);  // written to policy files only when not 0.5
  visit("dt", o.dt, false, false);
}

template <class Task, class Visit>  // Task: TaskParams or const TaskParams
void visit_task_fields(Task& t, Visit&& visit) {
  visit("force_max", t.force_max, true, false);
  visit("chi_x", t.chi_x, true, false);
  visit("chi_phi", t.chi_phi, true, false);
  visit("max_test_error", t.max_test_error, true, false);
  visit("w_p", t.w_p, true, false);
  visit("max_episode_steps", t.max_episode_steps, true, false);
  visit("x_init", t.x_init, true, false);
  visit("time_limit", t.time_limit, true, true);
}

}  // namespace nlinkrl
