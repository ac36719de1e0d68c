"""nlinkrl from Python: the batched N-link cart-pendulum and nlinkrl's policy files.

    import nlinkrl
    env = nlinkrl.VectorEnv(links=2, num_envs=64, seed=0)   # + model/task options, e.g. friction=0.1
    obs, infos = env.reset()
    obs, rewards, terminations, truncations, infos = env.step(actions)   # actions in [-1, 1], shape (64,)
    policy = nlinkrl.load_policy("models/ppo_2link.pt")  # callable: states (B, 2N+2) -> forces (B,) [N]

VectorEnv has the shape of Gymnasium's vector API without importing Gymnasium: same-step
autoreset (as nlinkrl's trainer: a copy that ended is reset in the same step; its last
observation is infos["final_obs"][k], infos["_final_obs"][k] is True), spaces as plain
attributes. With Gymnasium importable, make_gymnasium_env() returns a gymnasium.vector.VectorEnv.
Errors a caller can cause are one-line ValueErrors.
"""
import numpy as np

from ._nlinkrl import Policy, load_policy  # noqa: F401
from ._nlinkrl import VectorEnv as _NativeVectorEnv

__all__ = ["Box", "VectorEnv", "Policy", "load_policy", "make_gymnasium_env"]


class Box:
    """A space as plain attributes: shape, low, high, dtype (Gymnasium's Box without Gymnasium)."""

    def __init__(self, low, high, shape, dtype=np.float64):
        self.shape = tuple(shape)
        self.dtype = np.dtype(dtype)
        self.low = np.full(self.shape, low, dtype=self.dtype)
        self.high = np.full(self.shape, high, dtype=self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    def __repr__(self):
        return f"Box({self.low.flat[0]}, {self.high.flat[0]}, {self.shape}, {self.dtype})"


class VectorEnv(_NativeVectorEnv):
    """num_envs copies of the N-link pendulum on a cart (see the module's docstring).

    VectorEnv(links=1, num_envs=1, seed=0, autoreset=True, **options): options are the model's
    (cart_mass, link_mass, link_length, gravity, length_scale, mass_scale, friction,
    friction_eps, friction_law, integrator, rho_inf, substeps, dt) and the task's (force_max,
    chi_x, chi_phi, max_test_error, w_p, max_episode_steps, x_init, time_limit);
    the task defaults are the paper's for `links`. Observations are the states
    [x, phi1..phiN, xdot, phi1dot..phiNdot] (float64), actions a in [-1, 1] (force a * f_cart).
    """

    metadata = {"autoreset_mode": "same-step", "render_modes": []}

    def __init__(self, links=1, num_envs=1, seed=0, autoreset=True, **options):
        super().__init__(links=links, num_envs=num_envs, seed=seed, autoreset=autoreset, **options)
        d = self.state_dim
        self.single_observation_space = Box(-np.inf, np.inf, (d,))
        self.single_action_space = Box(-1.0, 1.0, (1,))
        self.observation_space = Box(-np.inf, np.inf, (self.num_envs, d))
        self.action_space = Box(-1.0, 1.0, (self.num_envs, 1))

    def close(self):
        pass


def make_gymnasium_env(links=1, num_envs=1, seed=0, **options):
    """The same environment as a gymnasium.vector.VectorEnv (needs Gymnasium importable)."""
    try:
        import gymnasium
        from gymnasium import spaces
    except ImportError as e:
        raise ImportError("make_gymnasium_env needs gymnasium (not a Debian package); "
                          "nlinkrl.VectorEnv has the same API without it") from e

    class GymnasiumVectorEnv(gymnasium.vector.VectorEnv):
        metadata = {"autoreset_mode": "same-step", "render_modes": []}

        def __init__(self):
            self.env = VectorEnv(links=links, num_envs=num_envs, seed=seed, **options)
            self.num_envs = num_envs
            d = self.env.state_dim
            self.single_observation_space = spaces.Box(-np.inf, np.inf, (d,), np.float64)
            self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float64)
            self.observation_space = spaces.Box(-np.inf, np.inf, (num_envs, d), np.float64)
            self.action_space = spaces.Box(-1.0, 1.0, (num_envs, 1), np.float64)

        def reset(self, *, seed=None, options=None):
            return self.env.reset(seed=seed, options=options)

        def step(self, actions):
            return self.env.step(np.asarray(actions, dtype=np.float64).reshape(self.num_envs))

    return GymnasiumVectorEnv()
