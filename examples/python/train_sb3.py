#!/usr/bin/python3
"""Stable-Baselines3's PPO on nlinkrl.VectorEnv (1 link, 8 copies), when stable_baselines3 is
importable (it is not a Debian package); then the paper's evaluation of the result in Python.

  PYTHONPATH=build/python /usr/bin/python3 examples/python/train_sb3.py [--timesteps 20000]"""
import argparse
import sys

import numpy as np

import nlinkrl

try:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv
except ImportError:
    print("train_sb3.py: skipped: stable_baselines3 is not importable (not a Debian package)")
    sys.exit(0)


class NlinkrlVecEnv(VecEnv):
    """SB3's VecEnv over nlinkrl.VectorEnv (same-step autoreset, as SB3 expects)."""

    def __init__(self, **kwargs):
        import gymnasium
        self.env = nlinkrl.VectorEnv(**kwargs)
        d = self.env.state_dim
        obs_space = gymnasium.spaces.Box(-np.inf, np.inf, (d,), np.float32)
        act_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)
        super().__init__(self.env.num_envs, obs_space, act_space)
        self._actions = None

    def reset(self):
        return self.env.reset()[0].astype(np.float32)

    def step_async(self, actions):
        self._actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs)

    def step_wait(self):
        obs, rewards, term, trunc, infos = self.env.step(self._actions)
        done = term | trunc
        out = [{} for _ in range(self.num_envs)]
        for k in np.flatnonzero(done):
            out[k]["terminal_observation"] = infos["final_obs"][k].astype(np.float32)
            out[k]["TimeLimit.truncated"] = bool(trunc[k] and not term[k])
        return obs.astype(np.float32), rewards.astype(np.float32), done, out

    def close(self):
        pass

    def get_attr(self, name, indices=None):
        return [getattr(self.env, name)] * self.num_envs

    def set_attr(self, name, value, indices=None):
        setattr(self.env, name, value)

    def env_method(self, *args, **kwargs):
        return [None] * self.num_envs

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * self.num_envs


ap = argparse.ArgumentParser()
ap.add_argument("--timesteps", type=int, default=20000)
a = ap.parse_args()
venv = NlinkrlVecEnv(links=1, num_envs=8, seed=0)
model = PPO("MlpPolicy", venv, n_steps=160, batch_size=64, seed=0, verbose=0)
model.learn(total_timesteps=a.timesteps)
env = nlinkrl.VectorEnv(links=1, num_envs=50, seed=12345, autoreset=False)
obs, _ = env.reset()
error = np.zeros(50)
for step in range(1, 5001):
    obs = env.step(model.predict(obs.astype(np.float32), deterministic=True)[0].reshape(50))[0]
    if step >= 3750:
        error = np.maximum(error, np.max(np.abs(obs[:, :2]), axis=1))
print(f"SB3 PPO, {a.timesteps} steps: {int(np.sum(error < 0.2))}/50 tests of 2.3 passed")
