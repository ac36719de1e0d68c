// nlinkrl.VectorEnv: PendulumBatch behind Gymnasium's vector API (reset, step with same-step
// autoreset as the trainer does it, spaces as plain attributes), without importing Gymnasium.
// The GIL is released while the copies step; actions are read in place when they are a
// contiguous float64 array, and the outputs are written straight into new numpy arrays.
#include <algorithm>
#include <cmath>
#include <memory>

#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/python/bindings.hpp"
#include "nlinkrl/util/error.hpp"

namespace py = pybind11;

namespace nlinkrl::python {
namespace {

using Actions = py::array_t<double, py::array::c_style | py::array::forcecast>;

// Caps: the batch's memory (about 8 matrices of K x (2N+2) doubles).
constexpr long kMaxEnvs = 1L << 20;

class VectorEnv {
 public:
  VectorEnv(int links, long num_envs, py::object seed, bool autoreset, const py::kwargs& kwargs)
      : autoreset_(autoreset) {
    if (num_envs < 1 || num_envs > kMaxEnvs)
      throw UserError(fmt::format("num_envs must be in 1..{}, got {}", kMaxEnvs, num_envs));
    seed_ = seed_value(seed);
    const EnvOptions o = env_options_from_kwargs(links, kwargs);
    model_ = std::make_unique<PendulumModel>(o.model, o.task);  // validates; the batch keeps a reference
    batch_ = std::make_unique<PendulumBatch>(*model_, static_cast<int>(num_envs), seed_);
    forces_.resize(num_envs);
  }

  int num_envs() const { return batch_->copies(); }
  int state_dim() const { return batch_->state_dim(); }
  const PendulumModel& model() const { return *model_; }

  // (obs, infos). seed: re-seeds the reset stream (None: the constructor's seed on the first
  // reset, then the stream continues). The same seed gives `nlinkrl eval --seed`'s tests.
  py::tuple reset(py::object seed, py::object options) {
    if (!options.is_none()) throw UserError("reset: options are not supported (pass None)");
    if (!seed.is_none()) batch_->rng().seed(seed_value(seed));
    else if (!reset_once_) batch_->rng().seed(seed_);
    reset_once_ = true;
    {
      py::gil_scoped_release release;
      batch_->reset_all();
    }
    return py::make_tuple(observation(), py::dict());
  }

  // (obs, rewards, terminations, truncations, infos). Actions in [-1, 1] (clipped, times
  // f_cart: the trainer's mapping). With autoreset, copies that ended are reset at once and
  // their last observation is infos["final_obs"][k] (with infos["_final_obs"][k] True).
  py::tuple step(const Actions& actions) {
    const long k = num_envs();
    if (!reset_once_) throw UserError("step before reset: call reset() first");
    if (!(actions.ndim() == 1 && actions.shape(0) == k) && !(actions.ndim() == 2 && actions.shape(0) == k && actions.shape(1) == 1))
      throw UserError(fmt::format("actions must have shape ({},) or ({}, 1), got {}", k, k, shape_text(actions)));
    const double* a = actions.data();
    py::array_t<double> rewards(k);
    py::array_t<bool> terminated(k), truncated(k);
    bool finite = true;
    long done = 0;
    {
      py::gil_scoped_release release;
      const double f_max = model_->task().force_max;
      for (long i = 0; i < k; ++i) {
        finite &= std::isfinite(a[i]);
        forces_[i] = std::clamp(a[i], -1.0, 1.0) * f_max;
      }
      if (finite) {
        batch_->step(forces_.data());
        double* r = rewards.mutable_data();
        bool* te = terminated.mutable_data();
        bool* tr = truncated.mutable_data();
        for (long i = 0; i < k; ++i) {
          r[i] = batch_->rewards()[i];
          te[i] = batch_->terminated()[i];
          tr[i] = batch_->truncated()[i];
          done += te[i] || tr[i];
        }
      }
    }
    if (!finite) throw UserError("actions must be finite");
    py::dict infos;
    if (autoreset_ && done > 0) {
      py::array_t<double> final_obs = observation();
      py::array_t<bool> mask(k);
      bool* m = mask.mutable_data();
      for (long i = 0; i < k; ++i) m[i] = batch_->terminated()[i] || batch_->truncated()[i];
      infos["final_obs"] = final_obs;
      infos["_final_obs"] = mask;
      py::gil_scoped_release release;
      batch_->reset_done();
    }
    return py::make_tuple(observation(), rewards, terminated, truncated, infos);
  }

  // The live K x (2N+2) state, no copy: writing to it sets the copies' states.
  py::array states_view(py::handle self) {
    auto& s = batch_->states();
    const auto d = static_cast<py::ssize_t>(sizeof(double));
    // Column-major K x D: element (k, i) at k + i*K.
    return py::array_t<double>({static_cast<py::ssize_t>(s.rows()), static_cast<py::ssize_t>(s.cols())},
                               {d, d * static_cast<py::ssize_t>(s.rows())}, s.data(), self);
  }

  void set_spring_dampers(const std::vector<double>& stiffness, const std::vector<double>& damping) {
    batch_->set_spring_dampers(SpringDampers{stiffness, damping});
  }
  // The curriculum's control values c_0..c_N: k_j = c_j, d_j = zeta c_j (paper 2.5).
  void set_assistance(const std::vector<double>& values, double zeta) {
    if (!(zeta >= 0 && std::isfinite(zeta))) throw UserError(fmt::format("zeta must be finite and >= 0, got {}", zeta));
    std::vector<double> damping(values.size());
    for (size_t j = 0; j < values.size(); ++j) damping[j] = zeta * values[j];
    batch_->set_spring_dampers(SpringDampers{values, damping});
  }
  py::tuple spring_dampers() const {
    const SpringDampers sd = batch_->spring_dampers();
    return py::make_tuple(py::array_t<double>(sd.stiffness.size(), sd.stiffness.data()),
                          py::array_t<double>(sd.damping.size(), sd.damping.data()));
  }
  py::array_t<int> episode_steps() const {
    return py::array_t<int>(batch_->episode_steps().size(), batch_->episode_steps().data());
  }

 private:
  static std::uint64_t seed_value(py::handle seed) {
    if (py::isinstance<py::bool_>(seed) || !py::isinstance<py::int_>(seed))
      throw UserError(fmt::format("seed must be a whole number in 0..2^64-1, got {}", py::str(py::repr(seed)).cast<std::string>()));
    try {
      return seed.cast<std::uint64_t>();  // a negative or too large int fails the cast
    } catch (const py::cast_error&) {
      throw UserError(fmt::format("seed must be in 0..2^64-1, got {}", py::str(seed).cast<std::string>()));
    }
  }
  static std::string shape_text(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s += fmt::format("{}{}", i ? ", " : "", a.shape(i));
    return s + (a.ndim() == 1 ? ",)" : ")");
  }
  // A new C-ordered K x D copy of the state (the row order the trainer's buffer uses).
  py::array_t<double> observation() {
    const auto& s = batch_->states();
    py::array_t<double> obs({s.rows(), s.cols()});
    double* o = obs.mutable_data();
    const long k = s.rows(), d = s.cols();
    py::gil_scoped_release release;
    for (long r = 0; r < k; ++r)
      for (long c = 0; c < d; ++c) o[r * d + c] = s(r, c);
    return obs;
  }

  std::unique_ptr<PendulumModel> model_;
  std::unique_ptr<PendulumBatch> batch_;
  std::vector<double> forces_;
  std::uint64_t seed_ = 0;
  bool autoreset_ = true, reset_once_ = false;
};

}  // namespace

void bind_vector_env(py::module_& m) {
  py::class_<VectorEnv>(m, "VectorEnv", py::dynamic_attr(),
                        "K copies of the N-link cart-pendulum, Gymnasium's vector API (see nlinkrl.VectorEnv)")
      .def(py::init<int, long, py::object, bool, const py::kwargs&>(), py::arg("links") = 1,
           py::arg("num_envs") = 1, py::arg("seed") = 0, py::arg("autoreset") = true)
      .def("reset", &VectorEnv::reset, py::kw_only(), py::arg("seed") = py::none(), py::arg("options") = py::none())
      .def("step", &VectorEnv::step, py::arg("actions"))
      .def("set_assistance", &VectorEnv::set_assistance, py::arg("values"), py::arg("zeta") = 0.1,
           "curriculum control values c_0..c_N: spring k_j = c_j, damper d_j = zeta c_j")
      .def("set_spring_dampers", &VectorEnv::set_spring_dampers, py::arg("stiffness"), py::arg("damping"))
      .def_property_readonly("spring_dampers", &VectorEnv::spring_dampers)
      .def_property_readonly("episode_steps", &VectorEnv::episode_steps)
      .def_property_readonly("states", [](py::object self) { return self.cast<VectorEnv&>().states_view(self); })
      .def_property_readonly("num_envs", &VectorEnv::num_envs)
      .def_property_readonly("state_dim", &VectorEnv::state_dim)
      .def_property_readonly("links", [](const VectorEnv& e) { return e.model().links(); })
      .def_property_readonly("dt", [](const VectorEnv& e) { return e.model().dt(); })
      .def_property_readonly("force_max", [](const VectorEnv& e) { return e.model().task().force_max; })
      .def_property_readonly("state_names", [](const VectorEnv& e) { return e.model().state_names(); })
      .def_property_readonly("description", [](const VectorEnv& e) { return e.model().describe(); })
      .def_property_readonly("options", [](const VectorEnv& e) {
        return env_options_to_dict(e.model().options(), e.model().task());
      });
}

}  // namespace nlinkrl::python
