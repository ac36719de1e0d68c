#!/usr/bin/python3
"""ctest python_sb3 (check_env, the VecEnv, reproducibility) and python_sb3_train (label
slow: PPO through nlinkrl.sb3.VecEnv passes the paper's evaluation on 1 link within 60 000
timesteps for each of 3 seeds). Stable-Baselines3 2.4.1 with Gymnasium 1.0.0 from
--thirdparty, else the user's installation; one 'skipped' line and exit 77 without either.

  tests/python/test_sb3.py --thirdparty ../shared/thirdparty/python [--train]"""
import argparse
import atexit
import os
import shutil
import sys
import tempfile
import time
import unittest
import warnings

ap = argparse.ArgumentParser()
ap.add_argument("--thirdparty", default="")
ap.add_argument("--train", action="store_true", help="the slow training test only")
ARGS, REST = ap.parse_known_args()
for lib in ("stable-baselines3-2.4.1", "gymnasium-1.0.0"):
    path = os.path.join(ARGS.thirdparty, lib)
    if ARGS.thirdparty and os.path.isdir(path):
        sys.path.insert(0, path)
try:
    import gymnasium  # noqa: F401
    import stable_baselines3
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env
    from stable_baselines3.common.vec_env import VecEnv as SB3VecEnv
except ImportError as e:
    print(f"test_sb3.py: skipped: stable_baselines3 and gymnasium not importable ({e.name}), no {ARGS.thirdparty or 'thirdparty folder'}")
    sys.exit(77)

import numpy as np  # noqa: E402
import torch  # noqa: E402

import nlinkrl  # noqa: E402
import nlinkrl.gym  # noqa: E402
import nlinkrl.sb3  # noqa: E402

torch.set_num_threads(1)
# SB3's logger makes a folder under the temporary directory for every learn() (SB3-<date>):
# point it at one of this run's own, removed at exit, so that tests leave nothing behind.
tempfile.tempdir = tempfile.mkdtemp(prefix="nlinkrl-test-sb3-")
atexit.register(shutil.rmtree, tempfile.tempdir, True)
# DESIGN's hyperparameters (docs/reproduction.md: SB3 on the reference environment).
PAPER = dict(n_steps=1280, batch_size=64, learning_rate=5e-4, device="cpu")


class Checks(unittest.TestCase):
    def test_sb3_check_env(self):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            for links in (1, 2, 3):
                check_env(nlinkrl.gym.CartPendulumEnv(links=links))
        self.assertEqual([str(x.message) for x in w], [])

    def test_no_warnings_from_the_vec_env(self):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            PPO("MlpPolicy", nlinkrl.sb3.VecEnv(links=1, num_envs=2), n_steps=32, batch_size=32, device="cpu").learn(64)
        self.assertEqual([str(x.message) for x in w], [])

    def test_vec_env_contract(self):
        env = nlinkrl.sb3.VecEnv(links=2, num_envs=8, seed=0, max_episode_steps=4)
        self.assertIsInstance(env, SB3VecEnv)
        obs = env.reset()
        self.assertEqual((obs.shape, obs.dtype), ((8, 6), np.float32))
        for i in range(4):
            obs, rewards, dones, infos = env.step(np.zeros((8, 1), np.float32))
        self.assertTrue(dones.all())
        self.assertTrue(all(info["TimeLimit.truncated"] for info in infos))
        self.assertEqual({info["episode"]["l"] for info in infos}, {4})
        self.assertTrue(np.all(np.abs(obs) <= 0.05))  # already reset (same-step, as SB3 expects)
        self.assertTrue(all(np.any(np.abs(info["terminal_observation"] - o) > 0) for info, o in zip(infos, obs)))

    def test_seed_reaches_the_env(self):
        a, b = nlinkrl.sb3.VecEnv(num_envs=3), nlinkrl.sb3.VecEnv(num_envs=3)
        a.seed(5)
        b.seed(5)
        first = a.reset()
        np.testing.assert_array_equal(first, b.reset())
        c = nlinkrl.sb3.VecEnv(num_envs=3)
        c.seed(6)
        self.assertFalse(np.array_equal(c.reset(), first))
        single = nlinkrl.VectorEnv(links=1, num_envs=1, seed=6).reset()[0][0]
        c.seed(6)
        np.testing.assert_array_equal(c.reset()[0], single.astype(np.float32))  # copy k seeded with seed + k

    def test_same_seed_same_actions(self):
        def run(seed):
            model = PPO("MlpPolicy", nlinkrl.sb3.VecEnv(links=2, num_envs=8), n_steps=64, batch_size=64, seed=seed,
                        device="cpu")
            model.learn(1024)
            obs = nlinkrl.VectorEnv(links=2, num_envs=16, seed=99).reset()[0].astype(np.float32)
            return model.predict(obs, deterministic=True)[0]

        first, again, other = run(5), run(5), run(6)
        np.testing.assert_array_equal(first, again)
        self.assertFalse(np.array_equal(first, other))


class Training(unittest.TestCase):
    def test_ppo_passes_the_paper_evaluation_on_1_link(self):
        for seed in (0, 1, 2):
            with self.subTest(seed=seed):
                t0 = time.time()
                model = PPO("MlpPolicy", nlinkrl.sb3.VecEnv(links=1, num_envs=1), seed=seed, **PAPER)
                callback = nlinkrl.sb3.PaperEvalCallback()
                model.learn(60_000, callback=callback)
                print(f"seed {seed}: passed={callback.passed} at {callback.passed_at} timesteps, "
                      f"evaluations {callback.evaluations}, {time.time() - t0:.1f} s", flush=True)
                self.assertTrue(callback.passed)
                self.assertLessEqual(callback.passed_at, 60_000)
                # The passing policy passes `nlinkrl eval`'s protocol again on its evaluation's tests.
                seed_used = seed * 1000 + len(callback.evaluations)
                again = nlinkrl.evaluate(nlinkrl.sb3.sb3_actor(model), 1, seed=seed_used)
                self.assertTrue(again["pass"], again["passed"])


def main():
    tests = "Training" if ARGS.train else "Checks"
    print(f"stable_baselines3 {stable_baselines3.__version__}, gymnasium {gymnasium.__version__}", flush=True)
    unittest.main(argv=[sys.argv[0], tests, *REST], verbosity=2)


if __name__ == "__main__":
    main()
