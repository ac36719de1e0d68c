"""nlinkrl for Stable-Baselines3 (needs stable_baselines3 2.x and Gymnasium importable).

    from stable_baselines3 import PPO
    import nlinkrl.sb3
    env = nlinkrl.sb3.VecEnv(links=1, num_envs=1)
    model = PPO("MlpPolicy", env, n_steps=1280, batch_size=64, learning_rate=5e-4, seed=5)
    model.learn(60_000, callback=nlinkrl.sb3.PaperEvalCallback())   # stops when 2.3 passes

VecEnv: SB3's VecEnv over the native batch (same-step autoreset, as SB3 expects: the last
observation of an ended copy is infos[k]["terminal_observation"], a time-limit truncation
is flagged infos[k]["TimeLimit.truncated"], and infos[k]["episode"] = {"r", "l", "t"} as
SB3's Monitor gives it). seed(s) makes the next reset draw copy k after seeding with s + k.

PaperEvalCallback: the paper's section 2.3 evaluation of the model being trained (n_test
deterministic 100 s tests), run at the end of a rollout when the paper's gate opens (the
rollout's mean reward > 0.9 and the last update's loss < 0.01; trigger="every": every
`eval_every` rollouts), and stopping the training at the first pass.
"""
import time

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv as _SB3VecEnv

from . import VectorEnv as _NativeEnv
from .protocol import evaluate

__all__ = ["VecEnv", "PaperEvalCallback", "sb3_actor"]


class VecEnv(_SB3VecEnv):
    """VecEnv(links=1, num_envs=1, seed=0, dtype=np.float32, render_mode=None, **options):
    num_envs copies of the N-link cart-pendulum as a stable_baselines3 VecEnv. Observations
    and rewards in `dtype` (float32, SB3's default; float64 keeps the native precision)."""

    def __init__(self, links=1, num_envs=1, seed=0, dtype=np.float32, render_mode=None, **options):
        self.env = _NativeEnv(links=links, num_envs=num_envs, seed=seed, autoreset_mode="same-step",
                              render_mode=render_mode, **options)
        self.dtype = np.dtype(dtype)
        d = self.env.state_dim
        self.render_mode = render_mode  # before SB3's __init__, which reads it through get_attr
        super().__init__(self.env.num_envs, spaces.Box(-np.inf, np.inf, (d,), self.dtype),
                         spaces.Box(-1.0, 1.0, (1,), np.float32))
        self._actions = None
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, dtype=np.int64)
        self._t0 = time.time()

    @property
    def options(self):
        """The native env's model and task options (for nlinkrl.evaluate and PaperEvalCallback)."""
        return self.env.options

    def reset(self):
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] if self._options and self._options[0] else None
        obs, _ = self.env.reset(seed=seeds, options=options)
        self._reset_seeds()
        self._reset_options()
        self._returns[:] = 0
        self._lengths[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs.astype(self.dtype, copy=False)

    def step_async(self, actions):
        self._actions = actions

    def step_wait(self):
        actions = np.asarray(self._actions, dtype=np.float64).reshape(self.num_envs)
        obs, rewards, term, trunc, infos = self.env.step(actions)
        self._returns += rewards
        self._lengths += 1
        done = term | trunc
        out = [{} for _ in range(self.num_envs)]
        if "final_obs" in infos:
            final = infos["final_obs"].astype(self.dtype, copy=False)
            t = round(time.time() - self._t0, 6)
            for k in np.flatnonzero(done):
                out[k]["terminal_observation"] = final[k]
                out[k]["TimeLimit.truncated"] = bool(trunc[k] and not term[k])
                out[k]["episode"] = {"r": float(self._returns[k]), "l": int(self._lengths[k]), "t": t}
            self._returns[done] = 0
            self._lengths[done] = 0
        return obs.astype(self.dtype, copy=False), rewards.astype(np.float32), done, out

    def close(self):
        self.env.close()

    def get_images(self):
        frames = self.env.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices

    def get_attr(self, attr_name, indices=None):
        value = getattr(self.env, attr_name) if attr_name not in ("render_mode",) else self.render_mode
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.env, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        result = getattr(self.env, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._indices(indices)]


def sb3_actor(model):
    """A deterministic act(states) -> actions in [-1, 1] for nlinkrl.evaluate from an SB3 model
    (the mean action, clipped, as SB3's predict(deterministic=True))."""
    import torch

    policy = model.policy

    def act(states):
        with torch.no_grad():
            obs = torch.as_tensor(np.asarray(states, dtype=np.float32))
            actions = policy._predict(obs, deterministic=True).cpu().numpy()
        return np.clip(actions.reshape(-1), -1.0, 1.0)

    return act


class PaperEvalCallback(BaseCallback):
    """The paper's evaluation (2.3) during SB3 training; stops the training at the first pass.

    PaperEvalCallback(links=None, seed=None, trigger="gate", eval_every=1, reward_threshold=0.9,
                      loss_threshold=0.01, stop_on_pass=True, n_test=None, n_eval=5000,
                      test_error="positions", verbose=0, **options)

    The system is the training env's (a nlinkrl.sb3.VecEnv) unless links/options are given.
    Evaluation i (1, 2, ...) uses the tests of `nlinkrl eval --seed (seed * 1000 + i)`, seed
    defaulting to the model's. After learn(): `passed` (bool), `passed_at` (timesteps at the
    pass), `evaluations` (a list of (timesteps, passed tests, tests))."""

    def __init__(self, links=None, seed=None, trigger="gate", eval_every=1, reward_threshold=0.9, loss_threshold=0.01,
                 stop_on_pass=True, n_test=None, n_eval=5000, test_error="positions", verbose=0, **options):
        super().__init__(verbose)
        if trigger not in ("gate", "every"):
            raise ValueError(f"trigger must be 'gate' or 'every', got {trigger!r}")
        self.links, self.seed, self.trigger, self.eval_every = links, seed, trigger, int(eval_every)
        self.reward_threshold, self.loss_threshold = float(reward_threshold), float(loss_threshold)
        self.stop_on_pass, self.n_test, self.n_eval, self.test_error = stop_on_pass, n_test, int(n_eval), test_error
        self.options = options
        self.passed, self.passed_at, self.evaluations = False, None, []
        self._rollouts, self._reward_sum, self._reward_n = 0, 0.0, 0

    def _init_callback(self):
        if self.links is None:
            env_options = dict(self.training_env.get_attr("options")[0])
            self.links = env_options.pop("links")
            self.options = {**env_options, **self.options}
        if self.seed is None:
            self.seed = self.model.seed if self.model.seed is not None else 0

    def _on_step(self):
        rewards = self.locals.get("rewards")
        if rewards is not None:
            self._reward_sum += float(np.sum(rewards))
            self._reward_n += int(np.size(rewards))
        n_steps = getattr(self.model, "n_steps", None)
        if not n_steps or self.n_calls % n_steps != 0:
            return True
        # The last step of a rollout: the policy that collected it, before its update.
        self._rollouts += 1
        mean_reward = self._reward_sum / max(1, self._reward_n)
        self._reward_sum, self._reward_n = 0.0, 0
        loss = self.model.logger.name_to_value.get("train/loss")
        if self.trigger == "gate":
            go = mean_reward > self.reward_threshold and loss is not None and loss < self.loss_threshold
        else:
            go = mean_reward > self.reward_threshold and self._rollouts % self.eval_every == 0
        if not go:
            return True
        result = evaluate(sb3_actor(self.model), self.links, seed=self.seed * 1000 + len(self.evaluations) + 1,
                          n_test=self.n_test, n_eval=self.n_eval, test_error=self.test_error, **self.options)
        self.evaluations.append((self.num_timesteps, result["passed"], result["tests"]))
        self.logger.record("eval/paper_passed", result["passed"])
        if self.verbose:
            print(f"timesteps {self.num_timesteps}: section 2.3 evaluation {result['passed']}/{result['tests']}")
        if result["pass"]:
            self.passed, self.passed_at = True, self.num_timesteps
            return not self.stop_on_pass
        return True
