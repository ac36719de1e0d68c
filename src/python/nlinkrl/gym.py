"""nlinkrl as Gymnasium environments (needs Gymnasium 1.x importable).

    import gymnasium, nlinkrl          # importing nlinkrl registers the ids below
    env = gymnasium.make("nlinkrl/CartPendulum-v0", links=2)                 # a gymnasium.Env
    envs = gymnasium.make_vec("nlinkrl/CartPendulum-v0", num_envs=64, links=2,
                              vectorization_mode="vector_entry_point")       # the native batch

Ids: nlinkrl/CartPendulum-v0 (kwarg links, default 1) and nlinkrl/CartPendulum{N}Link-v0 for
N = 1..4. Every model and task option of nlinkrl.VectorEnv passes through as a kwarg. The
episode length is the task's (max_episode_steps, truncation; time_limit=False for none), so
no TimeLimit wrapper is registered; gymnasium.make(..., max_episode_steps=M) adds one.
"""
import gymnasium
import numpy as np
from gymnasium import spaces

from . import VectorEnv, autoreset_mode_value

__all__ = ["CartPendulumEnv", "CartPendulumVectorEnv", "register_envs", "ENV_ID"]

ENV_ID = "nlinkrl/CartPendulum-v0"


class CartPendulumEnv(gymnasium.Env):
    """One N-link pendulum on a cart as a gymnasium.Env.

    CartPendulumEnv(links=1, render_mode=None, seed=0, **options): options as nlinkrl.VectorEnv.
    Observation: Box(-inf, inf, (2N+2,), float64), [x, phi1..phiN, xdot, phi1dot..phiNdot].
    Action: Box(-1, 1, (1,), float32), the force a * force_max (clipped to [-1, 1]).
    Reward: Eq. 1 of the paper (1 at the upright equilibrium). terminated: beyond chi_x or
    chi_phi (or a non-finite state); truncated: at max_episode_steps unless time_limit=False.
    reset(seed=None, options=None): options {"state": (2N+2,)} starts from that state. The first
    reset without a seed uses `seed` (default 0): the same start as nlinkrl.VectorEnv(num_envs=1,
    seed=seed). render_mode "rgb_array": render() -> (400, 600, 3) uint8.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, links=1, render_mode=None, seed=0, **options):
        self._env = VectorEnv(links=links, num_envs=1, seed=seed, autoreset_mode="disabled", **options)
        self._kwargs = dict(links=links, render_mode=render_mode, seed=seed, **options)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r} "
                             "('human' is not supported: show the rgb_array frames yourself)")
        self.render_mode = render_mode
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self._env.dt)))
        d = self._env.state_dim
        self.observation_space = spaces.Box(-np.inf, np.inf, (d,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._renderer = None
        self._force = 0.0

    @property
    def links(self):
        return self._env.links

    @property
    def options(self):
        return self._env.options

    @property
    def state(self):
        """The live (2N+2,) state (writable)."""
        return self._env.states[0]

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        native = None
        if options is not None:
            if not isinstance(options, dict):
                raise TypeError(f"reset: options must be a dict or None, got {options!r:.80}")
            unknown = set(options) - {"state"}
            if unknown:
                raise ValueError(f"reset: unknown option {sorted(unknown)[0]!r} (options: state)")
            if "state" in options:
                native = {"states": np.asarray(options["state"], dtype=np.float64).reshape(1, -1)}
        obs, _ = self._env.reset(seed=seed, options=native)
        self._force = 0.0
        return obs[0], {}

    def step(self, action):
        obs, reward, terminated, truncated, _ = self._env._step(action)
        if self.render_mode is not None:
            self._force = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1, 1)) * self._env.force_max
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), {}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from .render import Renderer
            self._renderer = Renderer.for_options(self._env.options)
        return self._renderer.draw(self._env.states[0], self._force)

    def close(self):
        self._env.close()
        super().close()

    def __getstate__(self):
        return {"kwargs": self._kwargs, "env": self._env, "force": self._force,
                "np_random": getattr(self, "_np_random", None), "np_random_seed": getattr(self, "_np_random_seed", None)}

    def __setstate__(self, state):
        self.__init__(**state["kwargs"])
        self._env = state["env"]
        self._force = state["force"]
        self._np_random = state["np_random"]
        if state["np_random_seed"] is not None:
            self._np_random_seed = state["np_random_seed"]


class CartPendulumVectorEnv(gymnasium.vector.VectorEnv):
    """num_envs copies in one native batch, as a gymnasium.vector.VectorEnv (the registered
    vector_entry_point). autoreset_mode: "next-step" (default, Gymnasium's), "same-step",
    "disabled", or a gymnasium.vector.AutoresetMode; metadata["autoreset_mode"] is the
    AutoresetMode (Gymnasium 1.1 on; its string value on 1.0). Observations float64
    (num_envs, 2N+2); actions (num_envs, 1) in [-1, 1]. render_mode "rgb_array": render()
    gives a tuple of frames of the first `render_envs` copies (default: all)."""

    def __init__(self, num_envs=1, links=1, seed=0, autoreset_mode="next-step", render_mode=None, render_envs=None,
                 **options):
        self._env = VectorEnv(links=links, num_envs=num_envs, seed=seed, autoreset_mode=autoreset_mode,
                              render_mode=render_mode, **options)
        self._kwargs = dict(num_envs=num_envs, links=links, seed=seed, autoreset_mode=self._env.autoreset_mode,
                            render_mode=render_mode, render_envs=render_envs, **options)
        self.num_envs = self._env.num_envs
        self.render_mode = render_mode
        self.render_envs = self.num_envs if render_envs is None else int(render_envs)
        self.metadata = {"autoreset_mode": autoreset_mode_value(self._env.autoreset_mode), "render_modes": ["rgb_array"],
                         "render_fps": int(round(1.0 / self._env.dt))}
        d = self._env.state_dim
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (d,), np.float64)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.num_envs, d), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (self.num_envs, 1), np.float64)
        self._renderer = None

    @property
    def native(self):
        """The nlinkrl.VectorEnv underneath (states, set_assistance, options, ...)."""
        return self._env

    @property
    def autoreset_mode(self):
        return self.metadata["autoreset_mode"]

    def reset(self, *, seed=None, options=None):
        if seed is None or isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            super().reset(seed=seed)  # seeds self.np_random as Gymnasium does
        return self._env._reset(seed, options)

    def step(self, actions):
        return self._env._step(actions)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from .render import Renderer
            self._renderer = Renderer.for_options(self._env.options)
        return tuple(self._renderer.draw(s) for s in np.array(self._env.states[:self.render_envs]))

    def close_extras(self, **kwargs):
        self._env.close()

    def __getstate__(self):
        return {"kwargs": self._kwargs, "env": self._env}

    def __setstate__(self, state):
        self.__init__(**state["kwargs"])
        self._env = state["env"]


def register_envs():
    """Registers nlinkrl/CartPendulum-v0 and nlinkrl/CartPendulum{N}Link-v0 (N = 1..4); a
    second call changes nothing. Called by `import nlinkrl` when Gymnasium is importable, and
    the target of the package's `gymnasium.envs` entry point."""
    from gymnasium.envs.registration import register, registry

    ids = [(ENV_ID, 1)] + [(f"nlinkrl/CartPendulum{n}Link-v0", n) for n in range(1, 5)]
    for env_id, links in ids:
        if env_id in registry:
            continue
        register(id=env_id, entry_point="nlinkrl.gym:CartPendulumEnv",
                 vector_entry_point="nlinkrl.gym:CartPendulumVectorEnv", kwargs={"links": links},
                 disable_env_checker=False)
