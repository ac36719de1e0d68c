// Argument checks shared by the module's classes: one-line errors instead of pybind11's
// multi-line overload listings, and no silent conversions (bools as numbers, masks dropped).
#include <climits>

#include <fmt/format.h>

#include "nlinkrl/python/bindings.hpp"

namespace py = pybind11;

namespace nlinkrl::python {

std::string short_repr(py::handle v) {
  std::string r;
  try {
    r = py::str(py::repr(v)).cast<std::string>();
  } catch (const py::error_already_set&) {
    r = "<unprintable>";
  }
  for (char& c : r)
    if (c == '\n' || c == '\r') c = ' ';
  if (r.size() > 80) r = r.substr(0, 77) + "...";
  return r;
}

static std::string type_name(py::handle v) { return py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>(); }

long long whole_number(py::handle v, const std::string& name, long long lo, long long hi) {
  const std::string type = type_name(v);
  if (py::isinstance<py::bool_>(v) || type == "bool_" || type == "bool" || !PyIndex_Check(v.ptr()))
    throw ArgumentTypeError(fmt::format("{} must be a whole number, got {} ({})", name, short_repr(v), type));
  py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(v.ptr()));
  if (!index) throw py::error_already_set();
  int overflow = 0;
  const long long value = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (overflow != 0 || value < lo || value > hi)
    throw UserError(fmt::format("{} must be in {}..{}, got {}", name, lo, hi, short_repr(v)));
  return value;
}

py::array_t<double, py::array::c_style> real_array(py::handle v, const std::string& name) {
  static const py::handle masked = py::object(py::module_::import("numpy.ma").attr("MaskedArray")).release();
  if (v.is_none() || py::isinstance<py::str>(v) || py::isinstance<py::bytes>(v))
    throw ArgumentTypeError(fmt::format("{} must be an array of numbers, got {} ({})", name, short_repr(v), type_name(v)));
  if (PyObject_IsInstance(v.ptr(), masked.ptr()) == 1)
    throw ArgumentTypeError(fmt::format("{} must not be a masked array (its mask would be ignored): pass "
                                        "a plain array, e.g. numpy.ma.filled(a, fill)", name));
  py::array a;
  if (py::isinstance<py::array>(v)) {
    a = py::reinterpret_borrow<py::array>(v);
  } else {
    try {
      a = py::array::ensure(v);
    } catch (const py::error_already_set&) {
    }
    if (!a) throw ArgumentTypeError(fmt::format("{} must be an array of numbers, got {} ({})", name, short_repr(v), type_name(v)));
  }
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b')
    throw ArgumentTypeError(fmt::format("{} must hold real numbers, got an array of dtype {}", name,
                                        py::str(a.dtype()).cast<std::string>()));
  using Out = py::array_t<double, py::array::c_style | py::array::forcecast>;
  if (a.dtype().equal(py::dtype::of<double>()) && (a.flags() & py::array::c_style)) return py::reinterpret_borrow<Out>(a);
  Out out = Out::ensure(a);
  if (!out) throw py::error_already_set();
  return out;
}

}  // namespace nlinkrl::python
