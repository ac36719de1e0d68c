// The pieces of the `nlinkrl` Python module (src/python/module.cpp registers them).
#pragma once

#include <mutex>
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/util/error.hpp"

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
EnvOptions env_options_from_kwargs(pybind11::handle links, const pybind11::kwargs& kwargs);
// The inverse, for Policy.env_options: a dict VectorEnv(**d) accepts (links included).
pybind11::dict env_options_to_dict(const ModelOptions& model, const TaskParams& task);

// An argument of the wrong type: a one-line nlinkrl.ArgumentTypeError (a TypeError that is
// also a ValueError, so code written against the earlier ValueErrors still catches it).
class ArgumentTypeError : public UserError {
 public:
  using UserError::UserError;
};

// repr(v) of at most 80 characters, for error lines.
std::string short_repr(pybind11::handle v);
// A whole number (int or numpy integer; never bool, float or str) in lo..hi.
long long whole_number(pybind11::handle v, const std::string& name, long long lo, long long hi);
// A real-valued numeric array (Python numbers, lists, numpy arrays of bool/int/float) as a
// C-ordered float64 array. Refused with an ArgumentTypeError: None, strings, object, complex
// or string dtypes, and masked arrays (whose mask would otherwise be dropped in silence).
pybind11::array_t<double, pybind11::array::c_style> real_array(pybind11::handle v, const std::string& name);

// One object (a VectorEnv or a Policy) used from several Python threads: every method holds
// the object's mutex for its whole call. A thread that finds it taken waits with the GIL
// released (so the holder can take the GIL back when it needs it: no deadlock); the holder
// releases the GIL only around pure C++ work on the object's own memory.
class ObjectLock {
 public:
  explicit ObjectLock(std::mutex& m) : lock_(m, std::try_to_lock) {
    if (!lock_.owns_lock()) {
      pybind11::gil_scoped_release release;
      lock_.lock();
    }
  }

 private:
  std::unique_lock<std::mutex> lock_;
};

}  // namespace nlinkrl::python
