// nlinkrl.load_policy(path): a policy file as a callable states -> forces [N], on the Eigen
// fast path (nlinkrl's own files) or the TorchScript module (any other), as `eval` runs it.
#include <memory>

#include <fmt/format.h>
#include <pybind11/numpy.h>

#include "nlinkrl/io/opened_policy.hpp"
#include "nlinkrl/python/bindings.hpp"
#include "nlinkrl/util/error.hpp"

namespace py = pybind11;

namespace nlinkrl::python {
namespace {

using States = py::array_t<double, py::array::c_style | py::array::forcecast>;

class Policy {
 public:
  Policy(const std::string& path, bool torchscript) : opened_(open_policy(path, torchscript)), path_(path) {
    dim_ = 2 * opened_.model.links + 2;
  }

  // (B, 2N+2) states (or one (2N+2,) state) -> (B,) forces within +-f_cart.
  py::array_t<double> call(const States& states) {
    const bool single = states.ndim() == 1;
    if (!(single && states.shape(0) == dim_) && !(states.ndim() == 2 && states.shape(1) == dim_))
      throw UserError(fmt::format("states must have shape (B, {}) or ({},) for {} links", dim_, dim_, opened_.model.links));
    const long b = single ? 1 : states.shape(0);
    if (b < 1) throw UserError("states must hold at least one state");
    py::array_t<double> out(b);
    const double* s = states.data();
    double* o = out.mutable_data();
    {
      py::gil_scoped_release release;
      scratch_.resize(b, dim_);
      for (long r = 0; r < b; ++r)
        for (long c = 0; c < dim_; ++c) scratch_(r, c) = s[r * dim_ + c];
      opened_.controller->forces(scratch_, forces_);
      for (long r = 0; r < b; ++r) o[r] = forces_[r];
    }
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
};

}  // namespace

void bind_policy(py::module_& m) {
  py::class_<Policy>(m, "Policy", "a loaded policy file: call it with states (B, 2N+2) to get forces (B,) in N")
      .def("__call__", &Policy::call, py::arg("states"))
      .def_property_readonly("path", &Policy::path)
      .def_property_readonly("fast", [](const Policy& p) { return p.opened().fast; })
      .def_property_readonly("description", [](const Policy& p) { return p.opened().description; })
      .def_property_readonly("links", [](const Policy& p) { return p.opened().model.links; })
      .def_property_readonly("force_max", [](const Policy& p) { return p.opened().task.force_max; })
      .def_property_readonly("meta", [](const Policy& p) {
        return py::module_::import("json").attr("loads")(p.opened().meta_json);
      })
      .def_property_readonly("env_options", [](const Policy& p) {
        return env_options_to_dict(p.opened().model, p.opened().task);
      }, "the keyword options of VectorEnv for the system this policy was made for");
  m.def("load_policy", [](const std::string& path, bool torchscript) { return Policy(path, torchscript); },
        py::arg("path"), py::arg("torchscript") = false,
        "a policy file as a callable states -> forces (Eigen fast path, TorchScript fallback)");
}

}  // namespace nlinkrl::python
