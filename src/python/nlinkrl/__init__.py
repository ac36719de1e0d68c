"""nlinkrl from Python: the batched N-link cart-pendulum and nlinkrl's policy files.

    import nlinkrl
    env = nlinkrl.VectorEnv(links=2, num_envs=64, seed=0)   # + model/task options, e.g. friction=0.1
    obs, infos = env.reset()
    obs, rewards, terminations, truncations, infos = env.step(actions)   # actions in [-1, 1], shape (64,)
    policy = nlinkrl.load_policy("models/ppo_2link.pt")  # callable: states (B, 2N+2) -> forces (B,) [N]

With Gymnasium importable, `import nlinkrl` also registers `nlinkrl/CartPendulum-v0`
(gymnasium.make / make_vec; see nlinkrl.gym), and nlinkrl.sb3 holds a Stable-Baselines3
VecEnv. Neither library is needed for the rest. Errors a caller can cause are one line:
ValueError, or nlinkrl.ArgumentTypeError (a TypeError and a ValueError) for a wrong type.
"""

import numpy as np

from . import _nlinkrl
from ._nlinkrl import ArgumentTypeError, Policy  # noqa: F401
from ._nlinkrl import _VectorEnv
from .protocol import default_n_test, evaluate  # noqa: F401

__version__ = _nlinkrl.__version__

__all__ = ["ArgumentTypeError", "Box", "VectorEnv", "Policy", "load_policy", "evaluate", "make_gymnasium_env",
           "__version__"]

try:  # Gymnasium's spaces when it is importable (sample(), seed(), contains() as Gymnasium's)
    from gymnasium import spaces as _gym_spaces
except Exception:  # noqa: BLE001 - not installed, or broken: the core works without it
    _gym_spaces = None


class Box:
    """A space as plain attributes: shape, low, high, dtype, and sample()/seed()/contains() as
    Gymnasium's Box (used only where Gymnasium is not importable)."""

    def __init__(self, low, high, shape, dtype=np.float64, seed=None):
        self.shape = tuple(shape)
        self.dtype = np.dtype(dtype)
        self.low = np.full(self.shape, low, dtype=self.dtype)
        self.high = np.full(self.shape, high, dtype=self.dtype)
        self._rng = np.random.default_rng(seed)

    def seed(self, seed=None):
        self._rng = np.random.default_rng(seed)
        return [seed]

    def sample(self):
        lo = np.where(np.isfinite(self.low), self.low, -1.0)
        hi = np.where(np.isfinite(self.high), self.high, 1.0)
        unbounded = ~np.isfinite(self.low) & ~np.isfinite(self.high)
        x = self._rng.uniform(lo, hi, size=self.shape)
        x[unbounded] = self._rng.normal(size=int(unbounded.sum()))
        return x.astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    __contains__ = contains

    def __repr__(self):
        return f"Box({self.low.flat[0]}, {self.high.flat[0]}, {self.shape}, {self.dtype})"


def _box(low, high, shape, dtype=np.float64):
    if _gym_spaces is not None:
        return _gym_spaces.Box(low, high, shape, dtype)
    return Box(low, high, shape, dtype)


AUTORESET_MODES = ("next-step", "same-step", "disabled")
_ENUM_NAMES = {"next-step": "NEXT_STEP", "same-step": "SAME_STEP", "disabled": "DISABLED"}


def autoreset_mode_value(mode):
    """gymnasium.vector.AutoresetMode.<mode> where Gymnasium has it (1.1 on), else its string
    value ('NextStep', 'SameStep', 'Disabled')."""
    try:
        from gymnasium.vector import AutoresetMode
        return AutoresetMode[_ENUM_NAMES[mode]]
    except Exception:  # noqa: BLE001 - Gymnasium 1.0 or none
        return {"next-step": "NextStep", "same-step": "SameStep", "disabled": "Disabled"}[mode]


def _restore(cls, kwargs, state):
    env = cls(**kwargs)
    env._set_state(state)
    return env


class VectorEnv(_VectorEnv):
    """num_envs copies of the N-link pendulum on a cart, with Gymnasium's vector API.

    VectorEnv(links=1, num_envs=1, seed=0, autoreset_mode="next-step", render_mode=None, **options)

    - options: the model's (cart_mass, link_mass, link_length, gravity, length_scale,
      mass_scale, friction, friction_eps, friction_law, integrator, rho_inf, substeps, dt) and
      the task's (force_max, chi_x, chi_phi, max_test_error, w_p, max_episode_steps, x_init,
      time_limit); the task defaults are the paper's for `links`.
    - Observations: the states [x, phi1..phiN, xdot, phi1dot..phiNdot], float64, (num_envs, 2N+2).
      Actions: a in [-1, 1] (clipped; the force is a * force_max), (num_envs,) or (num_envs, 1).
    - autoreset_mode: "next-step" (Gymnasium's default: a copy that ended is reset by the next
      step(), which returns its first observation with reward 0 and no flags), "same-step" (the
      trainer's and SB3's: reset before step() returns, the last observation in
      infos["final_obs"][k] with infos["_final_obs"][k] True) or "disabled" (ended copies run on
      until reset(options={"reset_mask": ...})); a gymnasium.vector.AutoresetMode works too.
      autoreset=False is "disabled" and autoreset=True "same-step" (the earlier meaning).
    - render_mode: None or "rgb_array" (render() -> a tuple of (400, 600, 3) uint8 frames).
    - One object may be used from several threads: its calls are serialised by a lock.
    """

    def __init__(self, links=1, num_envs=1, seed=0, autoreset_mode="next-step", render_mode=None, *,
                 autoreset=None, **options):
        if autoreset is not None:
            if not isinstance(autoreset, bool):
                raise ArgumentTypeError(f"autoreset must be True or False, got {autoreset!r}")
            autoreset_mode = "same-step" if autoreset else "disabled"
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r} "
                             "('human' is not supported: show the rgb_array frames yourself)")
        super().__init__(links, num_envs, seed, autoreset_mode, **options)
        self._init_kwargs = dict(links=links, num_envs=num_envs, seed=seed, autoreset_mode=self.autoreset_mode,
                                 render_mode=render_mode, **options)
        self.render_mode = render_mode
        self.metadata = {"autoreset_mode": autoreset_mode_value(self.autoreset_mode), "render_modes": ["rgb_array"],
                         "render_fps": int(round(1.0 / self.dt))}
        d = self.state_dim
        self.single_observation_space = _box(-np.inf, np.inf, (d,))
        self.single_action_space = _box(-1.0, 1.0, (1,))
        self.observation_space = _box(-np.inf, np.inf, (self.num_envs, d))
        self.action_space = _box(-1.0, 1.0, (self.num_envs, 1))
        self._renderer = None

    def reset(self, *, seed=None, options=None):
        """reset(*, seed=None, options=None) -> (obs, infos).

        seed: None (the constructor's seed on the first reset, then the stream continues), an
        int (re-seeds the stream: `nlinkrl eval --seed`'s tests), or a list of num_envs ints or
        Nones (copy k drawn right after seeding with seed[k]). options: None or a dict with
        "reset_mask" (bool (num_envs,): reset only those copies) and/or "states" ((num_envs,
        2N+2): initial states instead of random ones)."""
        return self._reset(seed, options)

    def step(self, actions):
        """step(actions) -> (obs, rewards, terminations, truncations, infos).

        actions: (num_envs,) or (num_envs, 1) in [-1, 1] (clipped; force = a * force_max).
        Rewards are Eq. 1's; termination beyond chi_x / chi_phi or a non-finite state;
        truncation at max_episode_steps (never with time_limit=False). Autoreset as
        autoreset_mode says (see the class's docs)."""
        return self._step(actions)

    def close(self):
        """Frees nothing yet but marks the env closed: later step()/reset() raise ValueError."""
        self._close()

    def set_assistance(self, values, zeta=0.1):
        """The curriculum's control values c_0..c_N (cart, then joints): springs k_j = c_j,
        dampers d_j = zeta c_j (paper 2.5), as `nlinkrl train --cl-values`."""
        self._set_assistance(_floats(values, "values"), _float(zeta, "zeta"))

    def set_spring_dampers(self, stiffness, damping):
        """Spring stiffness and damper coefficients, N + 1 of each (cart, then joints)."""
        self._set_spring_dampers(_floats(stiffness, "stiffness"), _floats(damping, "damping"))

    def render(self):
        """A tuple of (H, W, 3) uint8 frames, one per copy (render_mode="rgb_array"), else None."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from .render import Renderer
            self._renderer = Renderer.for_options(self.options)
        return tuple(self._renderer.draw(s) for s in np.array(self.states))

    def __reduce__(self):
        return (_restore, (type(self), self._init_kwargs, self._get_state()))

    def __repr__(self):
        return f"nlinkrl.VectorEnv({self.description}, num_envs={self.num_envs}, autoreset_mode={self.autoreset_mode!r})"


def _float(v, name):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ArgumentTypeError(f"{name} must be a number, got {v!r:.80}")
    return float(v)


def _floats(values, name):
    if isinstance(values, (str, bytes)) or values is None or isinstance(values, np.ma.MaskedArray):
        raise ArgumentTypeError(f"{name} must be a sequence of numbers, got {values!r:.80}")
    try:
        a = np.asarray(values)
    except Exception as e:  # noqa: BLE001
        raise ArgumentTypeError(f"{name} must be a sequence of numbers: {e}") from None
    if a.ndim != 1 or a.dtype.kind not in "iuf":
        raise ArgumentTypeError(f"{name} must be a flat sequence of numbers, got {values!r:.80}")
    return [float(x) for x in a]


def load_policy(path, torchscript=False):
    """A policy file (str or os.PathLike) as a callable Policy: states (B, 2N+2) -> forces (B,)
    in newtons, clamped to +-force_max; the Eigen fast path for nlinkrl's own files, the
    TorchScript module otherwise (or with torchscript=True). Safe to share between threads."""
    return _nlinkrl._load_policy(path, torchscript)


def make_gymnasium_env(links=1, num_envs=1, seed=0, **options):
    """The same environment as a gymnasium.vector.VectorEnv (needs Gymnasium importable);
    as gymnasium.make_vec("nlinkrl/CartPendulum-v0", num_envs, vectorization_mode="vector_entry_point")."""
    try:
        from .gym import CartPendulumVectorEnv
    except ImportError as e:
        raise ImportError("make_gymnasium_env needs gymnasium (not a Debian package); "
                          "nlinkrl.VectorEnv has the same API without it") from e
    return CartPendulumVectorEnv(num_envs=num_envs, links=links, seed=seed, **options)


def _register_with_gymnasium():
    """Registers nlinkrl/CartPendulum-v0 when Gymnasium is importable (quietly not otherwise)."""
    if _gym_spaces is None:
        return
    try:
        from .gym import register_envs
    except ImportError:
        return
    register_envs()


_register_with_gymnasium()
