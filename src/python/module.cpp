// The `nlinkrl` Python module's native part (nlinkrl/_nlinkrl*.so; nlinkrl/__init__.py wraps
// it). Every error a caller can cause is one line: nlinkrl::UserError a ValueError, an argument
// of the wrong type (ArgumentTypeError) a nlinkrl.ArgumentTypeError, which is both a TypeError
// and a ValueError.
#include <pybind11/pybind11.h>

#include "nlinkrl/build_info.hpp"
#include "nlinkrl/python/bindings.hpp"
#include "nlinkrl/util/error.hpp"

PYBIND11_MODULE(_nlinkrl, m) {
  m.doc() = "nlinkrl's batched N-link cart-pendulum and policy files, from Python";
  m.attr("__version__") = NLINKRL_VERSION;
  static PyObject* type_error = [] {
    PyObject* bases = PyTuple_Pack(2, PyExc_TypeError, PyExc_ValueError);
    PyObject* e = PyErr_NewExceptionWithDoc("nlinkrl.ArgumentTypeError",
                                            "an argument of the wrong type (a TypeError, and a ValueError too)", bases,
                                            nullptr);
    Py_DECREF(bases);
    return e;
  }();
  if (!type_error) throw pybind11::error_already_set();
  Py_INCREF(type_error);
  m.add_object("ArgumentTypeError", pybind11::handle(type_error));
  pybind11::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const nlinkrl::python::ArgumentTypeError& e) {
      PyErr_SetString(type_error, e.what());
    } catch (const nlinkrl::UserError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  nlinkrl::python::bind_vector_env(m);
  nlinkrl::python::bind_policy(m);
}
