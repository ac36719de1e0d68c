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
    if (!is_bool) throw UserError(fmt::format("{} must be True or False", name));
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!py::isinstance<py::str>(v)) throw UserError(fmt::format("{} must be a string", name));
  } else {
    if (is_bool) throw UserError(fmt::format("{} must be a number, got a bool", name));
  }
  try {
    return v.cast<T>();
  } catch (const py::cast_error&) {
    throw UserError(fmt::format("{} must be {}, got {}", name, std::is_integral_v<T> ? "a whole number" : "a number",
                                py::str(py::repr(v)).cast<std::string>()));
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

EnvOptions env_options_from_kwargs(int links, const py::kwargs& kwargs) {
  if (links < 1 || links > PendulumModel::kMaxLinks)
    throw UserError(fmt::format("links must be in 1..{}, got {}", PendulumModel::kMaxLinks, links));
  EnvOptions o;
  o.model.links = links;
  o.task = PendulumModel::default_task(links);
  for (const auto& [key, value] : kwargs) {
    const std::string name = key.cast<std::string>();
    const auto it = fields().find(name);
    if (it == fields().end()) {
      std::string names;
      for (const auto& [n, f] : fields()) names += (names.empty() ? "" : ", ") + n;
      throw UserError(fmt::format("unknown option '{}' (options: links, num_envs, seed, autoreset, {})", name, names));
    }
    it->second.set(o, value);
  }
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
