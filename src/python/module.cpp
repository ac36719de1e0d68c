// The `nlinkrl` Python module's native part (nlinkrl/_nlinkrl*.so; nlinkrl/__init__.py wraps
// it). Every error a caller can cause (nlinkrl::UserError) is a one-line ValueError.
#include <pybind11/pybind11.h>

#include "nlinkrl/python/bindings.hpp"
#include "nlinkrl/util/error.hpp"

PYBIND11_MODULE(_nlinkrl, m) {
  m.doc() = "nlinkrl's batched N-link cart-pendulum and policy files, from Python";
  pybind11::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const nlinkrl::UserError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  nlinkrl::python::bind_vector_env(m);
  nlinkrl::python::bind_policy(m);
}
