#!/usr/bin/python3
"""Random actions on 64 copies of the 2-link pendulum for 200 steps (autoreset on).

  PYTHONPATH=build/python /usr/bin/python3 examples/python/random_rollout.py"""
import numpy as np

import nlinkrl

env = nlinkrl.VectorEnv(links=2, num_envs=64, seed=0)
obs, infos = env.reset()
rng = np.random.default_rng(0)
total, episodes = np.zeros(env.num_envs), 0
for _ in range(200):
    actions = rng.uniform(-1.0, 1.0, size=env.num_envs)
    obs, rewards, terminations, truncations, infos = env.step(actions)
    total += rewards
    episodes += int(np.sum(terminations | truncations))
print(f"{env.description}: 200 random steps x {env.num_envs} copies, {episodes} episodes ended, "
      f"mean return per copy {total.mean():.2f}")
