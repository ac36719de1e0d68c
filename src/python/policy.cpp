// nlinkrl.load_policy(path): a policy file as a callable states -> forces [N], on the Eigen
// fast path (nlinkrl's own files) or the TorchScript module (any other), as `eval` runs it.
#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>

#include <fmt/format.h>
#include <pybind11/numpy.h>

#include "nlinkrl/io/opened_policy.hpp"
#include "nlinkrl/python/bindings.hpp"
#include "nlinkrl/util/error.hpp"

namespace py = pybind11;

namespace nlinkrl::python {
namespace {

class Policy {
 public:
  Policy(const std::string& path, bool torchscript) : opened_(open_policy(path, torchscript)), path_(path) {
    dim_ = 2 * opened_.model.links + 2;
  }

  // (B, 2N+2) states (or one (2N+2,) state) -> (B,) forces within +-f_cart. Finite states
  // only; the forces are clamped to +-f_cart whatever the file's module returns. One call at
  // a time per object (the forward's scratch is the object's): other threads wait.
  py::array_t<double> call(py::handle states_arg) {
    auto states = real_array(states_arg, "states");
    const bool single = states.ndim() == 1;
    if (!(single && states.shape(0) == dim_) && !(states.ndim() == 2 && states.shape(1) == dim_))
      throw UserError(fmt::format("states must have shape (B, {}) or ({},) for {} links", dim_, dim_, opened_.model.links));
    const long b = single ? 1 : states.shape(0);
    if (b < 1) throw UserError("states must hold at least one state");
    const double* s = states.data();
    for (long i = 0; i < b * dim_; ++i)
      if (!std::isfinite(s[i]))
        throw UserError(fmt::format("states must be finite: state {} has {}", i / dim_, s[i]));
    py::array_t<double> out(b);
    double* o = out.mutable_data();
    bool finite = true;
    {
      ObjectLock lock(mutex_);
      py::gil_scoped_release release;
      scratch_.resize(b, dim_);
      for (long r = 0; r < b; ++r)
        for (long c = 0; c < dim_; ++c) scratch_(r, c) = s[r * dim_ + c];
      opened_.controller->forces(scratch_, forces_);
      const double f = opened_.task.force_max;
      for (long r = 0; r < b; ++r) {
        finite &= !std::isnan(forces_[r]);
        o[r] = std::clamp(forces_[r], -f, f);
      }
    }
    if (!finite) throw UserError(fmt::format("{}: the policy returned NaN forces", path_));
    if (single) return out.attr("reshape")(py::tuple()).cast<py::array_t<double>>();
    return out;
  }

  const OpenedPolicy& opened() const { return opened_; }
  const std::string& path() const { return path_; }

 private:
  OpenedPolicy opened_;
  std::string path_;
  long dim_ = 0;
  Eigen::MatrixXd scratch_;
  Eigen::VectorXd forces_;
  std::mutex mutex_;
};

// A path as str or os.PathLike (bytes paths too); anything else is an ArgumentTypeError.
std::string path_of(py::handle p) {
  py::object s;
  if (py::isinstance<py::str>(p) || py::isinstance<py::bytes>(p) || py::hasattr(p, "__fspath__")) {
    s = py::module_::import("os").attr("fsdecode")(py::module_::import("os").attr("fspath")(p));
  } else {
    throw ArgumentTypeError(fmt::format("path must be a str or os.PathLike, got {}", short_repr(p)));
  }
  const std::string path = s.cast<std::string>();
  if (path.empty()) throw UserError("path must not be empty");
  if (path.find('\0') != std::string::npos) throw UserError("path must not contain a NUL character");
  return path;
}

}  // namespace

void bind_policy(py::module_& m) {
  py::class_<Policy>(m, "Policy",
                     "a loaded policy file: call it with states (B, 2N+2) to get forces (B,) in N, within +-f_cart; "
                     "safe to share between threads (calls are serialised)")
      .def("__call__", &Policy::call, py::arg("states"),
           "forces(states): states (B, 2N+2) or (2N+2,) -> forces (B,) or () in newtons, clamped to +-force_max")
      .def_property_readonly("path", &Policy::path)
      .def_property_readonly("fast", [](const Policy& p) { return p.opened().fast; },
                             "True on the Eigen fast path, False on the TorchScript module")
      .def_property_readonly("description", [](const Policy& p) { return p.opened().description; })
      .def_property_readonly("links", [](const Policy& p) { return p.opened().model.links; })
      .def_property_readonly("force_max", [](const Policy& p) { return p.opened().task.force_max; })
      .def_property_readonly("meta", [](const Policy& p) {
        return py::module_::import("json").attr("loads")(p.opened().meta_json);
      }, "the file's metadata (meta.json) as a dict")
      .def_property_readonly("env_options", [](const Policy& p) {
        return env_options_to_dict(p.opened().model, p.opened().task);
      }, "the keyword options of VectorEnv for the system this policy was made for");
  m.def("_load_policy", [](py::handle path, py::handle torchscript) {
          if (!py::isinstance<py::bool_>(torchscript))
            throw ArgumentTypeError(fmt::format("torchscript must be True or False, got {}", short_repr(torchscript)));
          return std::make_unique<Policy>(path_of(path), torchscript.cast<bool>());
        },
        py::arg("path"), py::arg("torchscript") = false,
        "load_policy(path, torchscript=False) -> Policy: a policy file (str or os.PathLike) as a callable "
        "states -> forces (the Eigen fast path for nlinkrl's files, the TorchScript module otherwise)");
}

}  // namespace nlinkrl::python
