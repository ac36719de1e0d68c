#!/usr/bin/python3
"""A shipped policy balancing the 2-link pendulum on 16 copies for 20 s (1000 steps).

  PYTHONPATH=build/python /usr/bin/python3 examples/python/policy_rollout.py [models/ppo_2link.pt]"""
import os
import sys

import numpy as np

import nlinkrl

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "models", "ppo_2link.pt")
policy = nlinkrl.load_policy(path)  # states -> forces [N]; Eigen fast path for nlinkrl files
env = nlinkrl.VectorEnv(**policy.env_options, num_envs=16, seed=1)
obs, _ = env.reset()
ended = 0
for _ in range(1000):
    obs, rewards, terminations, truncations, _ = env.step(policy(obs) / policy.force_max)
    ended += int(np.sum(terminations))
q = obs[:, :policy.links + 1]
print(f"{os.path.basename(path)} on {env.description}: {ended} of 16 copies fell in 20 s; "
      f"max |x, phi| at the end {np.max(np.abs(q)):.2e} ({policy.description})")
