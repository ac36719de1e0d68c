// nlinkrl.VectorEnv's native part: PendulumBatch behind Gymnasium's vector API (reset, step
// with next-step, same-step or no autoreset), without importing Gymnasium. One mutex per
// object makes it safe to share between Python threads (calls are serialised).
// The GIL is released while the copies step; actions are read in place when they are a
// contiguous float64 array, and the outputs are written straight into new numpy arrays.
#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>

#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/python/bindings.hpp"
#include "nlinkrl/util/error.hpp"

namespace py = pybind11;

namespace nlinkrl::python {
namespace {

// Caps: the batch's memory (about 8 matrices of K x (2N+2) doubles).
constexpr long kMaxEnvs = 1L << 20;

// Gymnasium's three autoreset modes (gymnasium.vector.AutoresetMode).
enum class Autoreset { kNextStep, kSameStep, kDisabled };

Autoreset autoreset_of(py::handle v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? Autoreset::kNextStep : Autoreset::kDisabled;
  py::object s = py::reinterpret_borrow<py::object>(v);
  if (py::hasattr(v, "value") && !py::isinstance<py::str>(v)) s = v.attr("value");  // an AutoresetMode
  if (py::isinstance<py::str>(s)) {
    const std::string m = s.cast<std::string>();
    if (m == "next-step" || m == "NextStep" || m == "next_step") return Autoreset::kNextStep;
    if (m == "same-step" || m == "SameStep" || m == "same_step") return Autoreset::kSameStep;
    if (m == "disabled" || m == "Disabled") return Autoreset::kDisabled;
    throw UserError(fmt::format("autoreset_mode must be 'next-step', 'same-step' or 'disabled' (or a "
                                "gymnasium.vector.AutoresetMode), got {}", short_repr(v)));
  }
  throw ArgumentTypeError(fmt::format("autoreset_mode must be a string, a gymnasium.vector.AutoresetMode or a bool, got {}",
                                      short_repr(v)));
}

const char* autoreset_name(Autoreset a) {
  switch (a) {
    case Autoreset::kNextStep: return "next-step";
    case Autoreset::kSameStep: return "same-step";
    default: return "disabled";
  }
}

class VectorEnv {
 public:
  VectorEnv(py::handle links, py::handle num_envs, py::handle seed, py::handle autoreset, const py::kwargs& kwargs)
      : autoreset_(autoreset_of(autoreset)) {
    const long k = static_cast<long>(whole_number(num_envs, "num_envs", 1, kMaxEnvs));
    seed_ = seed_value(seed);
    const EnvOptions o = env_options_from_kwargs(links, kwargs);
    model_ = std::make_unique<PendulumModel>(o.model, o.task);  // validates; the batch keeps a reference
    batch_ = std::make_unique<PendulumBatch>(*model_, static_cast<int>(k), seed_);
    forces_.resize(k);
    pending_.assign(k, 0);
  }

  int num_envs() const { return batch_->copies(); }
  int state_dim() const { return batch_->state_dim(); }
  const PendulumModel& model() const { return *model_; }
  Autoreset autoreset() const { return autoreset_; }
  bool closed() const { return closed_; }

  // (obs, infos). seed: None, an int (re-seeds the reset stream; the same seed gives `nlinkrl
  // eval --seed`'s tests) or one int-or-None per copy (copy k is drawn right after seeding
  // with seed[k], as a 1-copy env with that seed would be). None: the constructor's seed on
  // the first reset, then the stream continues. options: {"reset_mask": bool (K,)} resets only
  // those copies; {"states": (K, D) or (D,)} sets the (masked) copies' initial states.
  py::tuple reset(py::handle seed, py::handle options) {
    ObjectLock lock(mutex_);
    check_open();
    const long k = num_envs(), d = state_dim();
    std::vector<std::uint8_t> mask(k, 1);
    bool has_mask = false;
    std::optional<py::array_t<double, py::array::c_style>> states;
    if (!options.is_none()) {
      if (!py::isinstance<py::dict>(options))
        throw ArgumentTypeError(fmt::format("reset: options must be a dict or None, got {}", short_repr(options)));
      for (const auto& [key, value] : py::reinterpret_borrow<py::dict>(options)) {
        const std::string name = py::str(key).cast<std::string>();
        if (name == "reset_mask") {
          py::array m = py::array::ensure(value);
          if (!m || m.dtype().kind() != 'b' || m.ndim() != 1 || m.shape(0) != k)
            throw UserError(fmt::format("reset: options['reset_mask'] must be a bool array of shape ({},)", k));
          auto mb = py::array_t<bool, py::array::forcecast>::ensure(m);
          for (long i = 0; i < k; ++i) mask[i] = mb.at(i);
          has_mask = true;
        } else if (name == "states") {
          auto a = real_array(value, "reset: options['states']");
          if (!(a.ndim() == 2 && a.shape(0) == k && a.shape(1) == d) && !(a.ndim() == 1 && k == 1 && a.shape(0) == d))
            throw UserError(fmt::format("reset: options['states'] must have shape ({}, {})", k, d));
          for (py::ssize_t i = 0; i < a.size(); ++i)
            if (!std::isfinite(a.data()[i])) throw UserError("reset: options['states'] must be finite");
          states = a;
        } else {
          throw UserError(fmt::format("reset: unknown option '{}' (options: reset_mask, states)", name));
        }
      }
    }
    if (has_mask && !reset_once_) throw UserError("reset: options['reset_mask'] needs an earlier full reset");
    std::vector<std::optional<std::uint64_t>> seeds(k);
    bool per_copy = false;
    if (py::isinstance<py::list>(seed) || py::isinstance<py::tuple>(seed) || py::isinstance<py::array>(seed)) {
      py::sequence list = py::reinterpret_borrow<py::sequence>(py::isinstance<py::array>(seed) ? seed.attr("tolist")() : seed);
      if (static_cast<long>(py::len(list)) != k)
        throw UserError(fmt::format("reset: a list of seeds must have num_envs = {} entries, got {}", k, py::len(list)));
      for (long i = 0; i < k; ++i)
        if (!list[i].is_none()) seeds[i] = seed_value(list[i]);
      per_copy = true;
    } else if (!seed.is_none()) {
      batch_->rng().seed(seed_value(seed));
    } else if (!reset_once_) {
      batch_->rng().seed(seed_);
    }
    if (per_copy && !reset_once_) batch_->rng().seed(seed_);
    reset_once_ = true;
    {
      py::gil_scoped_release release;
      for (long i = 0; i < k; ++i) {
        if (!mask[i]) continue;
        if (seeds[i]) batch_->rng().seed(*seeds[i]);
        batch_->reset(static_cast<int>(i));
        if (states)
          for (long c = 0; c < d; ++c) batch_->states()(i, c) = states->data()[i * d + c];
        pending_[i] = 0;
      }
    }
    return py::make_tuple(observation(), py::dict());
  }

  // (obs, rewards, terminations, truncations, infos). Actions in [-1, 1] (clipped, times
  // f_cart: the trainer's mapping). Autoreset: see the module's docs (nlinkrl/__init__.py).
  py::tuple step(py::handle actions_arg) {
    auto actions = real_array(actions_arg, "actions");
    ObjectLock lock(mutex_);
    check_open();
    const long k = num_envs();
    if (!reset_once_) throw UserError("step before reset: call reset() first");
    if (!(actions.ndim() == 1 && actions.shape(0) == k) && !(actions.ndim() == 2 && actions.shape(0) == k && actions.shape(1) == 1) &&
        !(k == 1 && actions.ndim() == 0))
      throw UserError(fmt::format("actions must have shape ({},) or ({}, 1), got {}", k, k, shape_text(actions)));
    const double* a = actions.data();
    py::array_t<double> rewards(k);
    py::array_t<bool> terminated(k), truncated(k);
    bool finite = true;
    long done = 0, restarted = 0;
    {
      py::gil_scoped_release release;
      const double f_max = model_->task().force_max;
      for (long i = 0; i < k; ++i) {
        finite &= std::isfinite(a[i]);
        forces_[i] = std::clamp(a[i], -1.0, 1.0) * f_max;
      }
      if (finite) {
        // Next-step: the copies that ended in the previous step are reset now instead of
        // stepped (reward 0, no flags); the others step. The reset states are drawn first,
        // in copy order, and kept through the batch's step.
        if (autoreset_ == Autoreset::kNextStep) {
          for (long i = 0; i < k; ++i)
            if (pending_[i]) {
              batch_->reset(static_cast<int>(i));
              ++restarted;
            }
          if (restarted) {
            saved_.resize(restarted, state_dim());
            for (long i = 0, j = 0; i < k; ++i)
              if (pending_[i]) saved_.row(j++) = batch_->states().row(i);
          }
        }
        batch_->step(forces_.data());
        double* r = rewards.mutable_data();
        bool* te = terminated.mutable_data();
        bool* tr = truncated.mutable_data();
        for (long i = 0, j = 0; i < k; ++i) {
          if (restarted && pending_[i]) {
            batch_->states().row(i) = saved_.row(j++);
            batch_->set_episode_steps(static_cast<int>(i), 0);
            r[i] = 0.0;
            te[i] = tr[i] = false;
            pending_[i] = 0;
            continue;
          }
          r[i] = batch_->rewards()[i];
          te[i] = batch_->terminated()[i];
          tr[i] = batch_->truncated()[i];
          done += te[i] || tr[i];
          if (autoreset_ == Autoreset::kNextStep) pending_[i] = te[i] || tr[i];
        }
      }
    }
    if (!finite) throw UserError("actions must be finite");
    py::dict infos;
    if (autoreset_ == Autoreset::kSameStep && done > 0) {
      py::array_t<double> final_obs = observation();
      py::array_t<bool> mask(k);
      bool* m = mask.mutable_data();
      const bool* te = terminated.data();
      const bool* tr = truncated.data();
      for (long i = 0; i < k; ++i) m[i] = te[i] || tr[i];
      infos["final_obs"] = final_obs;
      infos["_final_obs"] = mask;
      infos["final_info"] = py::dict();
      infos["_final_info"] = mask.attr("copy")();
      py::gil_scoped_release release;
      for (long i = 0; i < k; ++i)
        if (m[i]) batch_->reset(static_cast<int>(i));
    }
    return py::make_tuple(observation(), rewards, terminated, truncated, infos);
  }

  void close() {
    ObjectLock lock(mutex_);
    closed_ = true;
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
    ObjectLock lock(mutex_);
    batch_->set_spring_dampers(SpringDampers{stiffness, damping});
  }
  // The curriculum's control values c_0..c_N: k_j = c_j, d_j = zeta c_j (paper 2.5).
  void set_assistance(const std::vector<double>& values, double zeta) {
    if (!(zeta >= 0 && std::isfinite(zeta))) throw UserError(fmt::format("zeta must be finite and >= 0, got {}", zeta));
    std::vector<double> damping(values.size());
    for (size_t j = 0; j < values.size(); ++j) damping[j] = zeta * values[j];
    set_spring_dampers(values, damping);
  }
  py::tuple spring_dampers() const {
    const SpringDampers sd = batch_->spring_dampers();
    return py::make_tuple(py::array_t<double>(sd.stiffness.size(), sd.stiffness.data()),
                          py::array_t<double>(sd.damping.size(), sd.damping.data()));
  }
  py::array_t<int> episode_steps() const {
    return py::array_t<int>(batch_->episode_steps().size(), batch_->episode_steps().data());
  }

  // Everything a pickle needs beyond the constructor's arguments: states, counters, the
  // reset stream, pending next-step resets, coefficients.
  py::tuple get_state() {
    ObjectLock lock(mutex_);
    std::ostringstream rng;
    rng << batch_->rng();
    const auto& s = batch_->states();
    py::array_t<double> states({s.rows(), s.cols()});
    for (long r = 0; r < s.rows(); ++r)
      for (long c = 0; c < s.cols(); ++c) states.mutable_at(r, c) = s(r, c);
    const SpringDampers sd = batch_->spring_dampers();
    return py::make_tuple(states, batch_->episode_steps(), py::bytes(rng.str()), pending_, reset_once_, closed_,
                          sd.stiffness, sd.damping);
  }
  void set_state(const py::tuple& t) {
    ObjectLock lock(mutex_);
    if (t.size() != 8) throw UserError("VectorEnv: not a saved state");
    auto states = t[0].cast<py::array_t<double, py::array::c_style | py::array::forcecast>>();
    const auto steps = t[1].cast<std::vector<int>>();
    const long k = num_envs(), d = state_dim();
    if (states.ndim() != 2 || states.shape(0) != k || states.shape(1) != d || static_cast<long>(steps.size()) != k)
      throw UserError("VectorEnv: the saved state is for another shape");
    for (long r = 0; r < k; ++r)
      for (long c = 0; c < d; ++c) batch_->states()(r, c) = states.at(r, c);
    for (long r = 0; r < k; ++r) batch_->set_episode_steps(static_cast<int>(r), steps[r]);
    std::istringstream rng(t[2].cast<std::string>());
    rng >> batch_->rng();
    pending_ = t[3].cast<std::vector<std::uint8_t>>();
    reset_once_ = t[4].cast<bool>();
    closed_ = t[5].cast<bool>();
    const auto stiffness = t[6].cast<std::vector<double>>(), damping = t[7].cast<std::vector<double>>();
    bool any = false;
    for (double v : stiffness) any |= v != 0;
    for (double v : damping) any |= v != 0;
    if (any) batch_->set_spring_dampers(SpringDampers{stiffness, damping});
  }

 private:
  void check_open() const {
    if (closed_) throw UserError("the environment is closed (make a new one)");
  }
  static std::uint64_t seed_value(py::handle seed) {
    const std::string type = py::str(py::type::handle_of(seed).attr("__name__")).cast<std::string>();
    if (py::isinstance<py::bool_>(seed) || type == "bool_" || !PyIndex_Check(seed.ptr()))
      throw ArgumentTypeError(fmt::format("seed must be a whole number in 0..2^64-1, got {}", short_repr(seed)));
    try {
      py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(seed.ptr()));
      if (!index) throw py::error_already_set();
      return index.cast<std::uint64_t>();  // a negative or too large int fails the cast
    } catch (const py::cast_error&) {
      throw UserError(fmt::format("seed must be in 0..2^64-1, got {}", short_repr(seed)));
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
  std::vector<std::uint8_t> pending_;  // next-step: copies to reset in the next step
  Eigen::MatrixXd saved_;
  std::uint64_t seed_ = 0;
  Autoreset autoreset_ = Autoreset::kNextStep;
  bool reset_once_ = false, closed_ = false;
  std::mutex mutex_;
};

}  // namespace

void bind_vector_env(py::module_& m) {
  // The public methods, with their signatures and docs, are nlinkrl.VectorEnv's (Python);
  // these take plain objects so that every wrong argument gets one line of error.
  py::class_<VectorEnv>(m, "_VectorEnv", py::dynamic_attr(), "the native batch behind nlinkrl.VectorEnv")
      .def(py::init([](py::handle links, py::handle num_envs, py::handle seed, py::handle autoreset_mode,
                       const py::kwargs& kwargs) {
             return std::make_unique<VectorEnv>(links, num_envs, seed, autoreset_mode, kwargs);
           }),
           py::arg("links"), py::arg("num_envs"), py::arg("seed"), py::arg("autoreset_mode"))
      .def("_reset", &VectorEnv::reset, py::arg("seed"), py::arg("options"))
      .def("_step", &VectorEnv::step, py::arg("actions"))
      .def("_close", &VectorEnv::close)
      .def("_get_state", &VectorEnv::get_state)
      .def("_set_state", &VectorEnv::set_state)
      .def("_set_assistance", &VectorEnv::set_assistance, py::arg("values"), py::arg("zeta"))
      .def("_set_spring_dampers", &VectorEnv::set_spring_dampers, py::arg("stiffness"), py::arg("damping"))
      .def_property_readonly("spring_dampers", &VectorEnv::spring_dampers,
                             "(stiffness, damping): the coefficients in use, N + 1 of each")
      .def_property_readonly("episode_steps", &VectorEnv::episode_steps, "steps of each copy's current episode")
      .def_property_readonly("states", [](py::object self) { return self.cast<VectorEnv&>().states_view(self); },
                             "the live (num_envs, 2N+2) state, no copy (writable; not guarded against other threads)")
      .def_property_readonly("num_envs", &VectorEnv::num_envs)
      .def_property_readonly("state_dim", &VectorEnv::state_dim, "2N+2")
      .def_property_readonly("closed", &VectorEnv::closed)
      .def_property_readonly("autoreset_mode", [](const VectorEnv& e) { return autoreset_name(e.autoreset()); },
                             "'next-step', 'same-step' or 'disabled'")
      .def_property_readonly("links", [](const VectorEnv& e) { return e.model().links(); })
      .def_property_readonly("dt", [](const VectorEnv& e) { return e.model().dt(); }, "seconds per step")
      .def_property_readonly("force_max", [](const VectorEnv& e) { return e.model().task().force_max; },
                             "f_cart [N]: the force of action 1")
      .def_property_readonly("max_episode_steps", [](const VectorEnv& e) { return e.model().task().max_episode_steps; })
      .def_property_readonly("time_limit", [](const VectorEnv& e) { return e.model().task().time_limit; })
      .def_property_readonly("state_names", [](const VectorEnv& e) { return e.model().state_names(); })
      .def_property_readonly("description", [](const VectorEnv& e) { return e.model().describe(); })
      .def_property_readonly("options", [](const VectorEnv& e) {
        return env_options_to_dict(e.model().options(), e.model().task());
      }, "every model and task option, as keyword arguments VectorEnv(**options) accepts");
}

}  // namespace nlinkrl::python
