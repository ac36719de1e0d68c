#include <algorithm>
#include <climits>
#include <cmath>
#include <functional>
#include <map>

#include <fmt/format.h>

#include "nlinkrl/python/bindings.hpp"
#include "nlinkrl/util/error.hpp"

namespace py = pybind11;

namespace nlinkrl::python {
namespace {

// One table of every option: its name, how to read it from Python, how to write it back.
struct Field {
  std::function<void(EnvOptions&, py::handle)> set;
  std::function<py::object(const EnvOptions&)> get;
};

template <class T>
T as(py::handle v, const std::string& name) {
  // bool is an int in Python: refuse it where a number is meant, and numbers where a bool is.
  const bool is_bool = py::isinstance<py::bool_>(v);
  if constexpr (std::is_same_v<T, bool>) {
    if (!is_bool) throw ArgumentTypeError(fmt::format("{} must be True or False, got {}", name, short_repr(v)));
    return v.cast<bool>();
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!py::isinstance<py::str>(v)) throw ArgumentTypeError(fmt::format("{} must be a string, got {}", name, short_repr(v)));
    return v.cast<std::string>();
  } else if constexpr (std::is_integral_v<T>) {
    return static_cast<T>(whole_number(v, name, 0, INT_MAX));
  } else {
    if (is_bool || (!PyFloat_Check(v.ptr()) && !PyIndex_Check(v.ptr()) &&
                    !py::isinstance(v, py::module_::import("numpy").attr("floating"))))
      throw ArgumentTypeError(fmt::format("{} must be a number, got {}", name, short_repr(v)));
    const double d = PyFloat_AsDouble(v.ptr());
    if (d == -1.0 && PyErr_Occurred()) throw py::error_already_set();
    if (!std::isfinite(d)) throw UserError(fmt::format("{} must be finite, got {}", name, short_repr(v)));
    return d;
  }
}

#define NLINKRL_FIELD(part, name, type)                                                              \
  {                                                                                                  \
#name, Field {                                                                                   \
      [](EnvOptions& o, py::handle v) { o.part.name = as<type>(v, #name); },                         \
          [](const EnvOptions& o) { return py::object(py::cast(o.part.name)); }                      \
    }                                                                                                \
  }

const std::map<std::string, Field>& fields() {
  static const std::map<std::string, Field> table{
      NLINKRL_FIELD(model, cart_mass, double),      NLINKRL_FIELD(model, link_mass, double),
      NLINKRL_FIELD(model, link_length, double),    NLINKRL_FIELD(model, gravity, double),
      NLINKRL_FIELD(model, length_scale, double),   NLINKRL_FIELD(model, mass_scale, double),
      NLINKRL_FIELD(model, friction, double),       NLINKRL_FIELD(model, friction_eps, double),
      NLINKRL_FIELD(model, friction_law, std::string), NLINKRL_FIELD(model, integrator, std::string),
      NLINKRL_FIELD(model, rho_inf, double),        NLINKRL_FIELD(model, substeps, int),
      NLINKRL_FIELD(model, dt, double),             NLINKRL_FIELD(task, force_max, double),
      NLINKRL_FIELD(task, chi_x, double),           NLINKRL_FIELD(task, chi_phi, double),
      NLINKRL_FIELD(task, max_test_error, double),  NLINKRL_FIELD(task, w_p, double),
      NLINKRL_FIELD(task, max_episode_steps, int),  NLINKRL_FIELD(task, x_init, double),
      NLINKRL_FIELD(task, time_limit, bool),
  };
  return table;
}

}  // namespace

EnvOptions env_options_from_kwargs(py::handle links_arg, const py::kwargs& kwargs) {
  const int links = static_cast<int>(whole_number(links_arg, "links", 1, PendulumModel::kMaxLinks));
  EnvOptions o;
  o.model.links = links;
  o.task = PendulumModel::default_task(links);
  for (const auto& [key, value] : kwargs) {
    const std::string name = key.cast<std::string>();
    const auto it = fields().find(name);
    if (it == fields().end()) {
      std::string names;
      for (const auto& [n, f] : fields()) names += (names.empty() ? "" : ", ") + n;
      throw UserError(fmt::format("unknown option '{}' (options: links, num_envs, seed, autoreset_mode, render_mode, {})", name, names));
    }
    it->second.set(o, value);
  }
  // Starts are uniform in +-x_init: beyond the termination bounds every episode would end in
  // its first step (and near 1e308 the draw itself overflows to inf).
  const double bound = std::min(o.task.chi_x, o.task.chi_phi);
  if (!(o.task.x_init >= 0 && o.task.x_init < bound))
    throw UserError(fmt::format("x_init must be in [0, min(chi_x, chi_phi)) = [0, {:g}), got {:g}", bound, o.task.x_init));
  return o;
}

py::dict env_options_to_dict(const ModelOptions& model, const TaskParams& task) {
  const EnvOptions o{model, task};
  py::dict d;
  d["links"] = model.links;
  for (const auto& [name, f] : fields()) d[py::str(name)] = f.get(o);
  return d;
}

}  // namespace nlinkrl::python
