#!/usr/bin/python3
"""Stable-Baselines3's PPO on nlinkrl.sb3.VecEnv (the native batch as an SB3 VecEnv), stopped by
the paper's section 2.3 evaluation (nlinkrl.sb3.PaperEvalCallback) or the budget; prints one
line. Needs stable_baselines3 and gymnasium importable (neither is a Debian package).

  PYTHONPATH=build/python /usr/bin/python3 examples/python/train_sb3.py --links 1 --seed 0 --timesteps 60000"""
import argparse
import sys

import nlinkrl

try:
    from stable_baselines3 import PPO

    import nlinkrl.sb3
except ImportError as e:
    print(f"train_sb3.py: skipped: {e.name} is not importable (not a Debian package)")
    sys.exit(0)

ap = argparse.ArgumentParser()
ap.add_argument("--links", type=int, default=1)
ap.add_argument("--seed", type=int, default=0)
ap.add_argument("--timesteps", type=int, default=60000)
ap.add_argument("--copies", type=int, default=1)
a = ap.parse_args()
env = nlinkrl.sb3.VecEnv(links=a.links, num_envs=a.copies)
steps = nlinkrl.VectorEnv(links=a.links).max_episode_steps // a.copies  # one episode's length per rollout
model = PPO("MlpPolicy", env, n_steps=steps, batch_size=64, learning_rate=5e-4, seed=a.seed, device="cpu")
callback = nlinkrl.sb3.PaperEvalCallback()
model.learn(total_timesteps=a.timesteps, callback=callback)
last = callback.evaluations[-1] if callback.evaluations else None
if callback.passed:
    print(f"SB3 PPO, {a.links} link(s), seed {a.seed}: passed the 2.3 evaluation at {callback.passed_at} timesteps "
          f"({len(callback.evaluations)} evaluations)")
else:
    result = nlinkrl.evaluate(nlinkrl.sb3.sb3_actor(model), a.links, seed=a.seed * 1000)
    print(f"SB3 PPO, {a.links} link(s), seed {a.seed}, {model.num_timesteps} timesteps: not passed "
          f"({result['passed']}/{result['tests']} tests of 2.3 passed)")
