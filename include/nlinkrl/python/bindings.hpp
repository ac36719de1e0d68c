// The pieces of the `nlinkrl` Python module (src/python/module.cpp registers them).
#pragma once

#include <string>

#include <pybind11/pybind11.h>

#include "nlinkrl/env/pendulum_model.hpp"

namespace nlinkrl::python {

// VectorEnv: K copies of the environment with the shape of Gymnasium's vector API.
void bind_vector_env(pybind11::module_& m);
// load_policy(path) -> Policy, a callable states -> forces.
void bind_policy(pybind11::module_& m);

// The keyword options of VectorEnv: every ModelOptions and TaskParams field by its name. A
// name that is neither, or a value of the wrong type, is a UserError naming it.
struct EnvOptions {
  ModelOptions model;
  TaskParams task;
};
EnvOptions env_options_from_kwargs(int links, const pybind11::kwargs& kwargs);
// The inverse, for Policy.env_options: a dict VectorEnv(**d) accepts (links included).
pybind11::dict env_options_to_dict(const ModelOptions& model, const TaskParams& task);

}  // namespace nlinkrl::python
