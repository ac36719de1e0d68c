#!/usr/bin/python3
"""ctest python_module: the `nlinkrl` Python module against the nlinkrl executable.

  PYTHONPATH=build/python /usr/bin/python3 tests/python/test_module.py --nlinkrl build/nlinkrl --models models

Every expected value comes from the executable (simulate, eval, animate) or from the task's
rules, never from the module itself."""
import argparse
import csv
import io
import json
import os
import subprocess
import sys
import tempfile
import threading
import unittest

import numpy as np

import nlinkrl

ARGS = None


def cli(*args):
    done = subprocess.run([ARGS.nlinkrl, *map(str, args)], capture_output=True, text=True)
    if done.returncode != 0:
        raise AssertionError(f"nlinkrl {' '.join(map(str, args))} failed: {done.stderr.strip()}")
    return done.stdout


def simulate(links, state, force, steps, **flags):
    extra = [f"--{k.replace('_', '-')}={v}" for k, v in flags.items()]
    out = cli("simulate", "--links", links, "--state=" + ",".join(repr(float(v)) for v in state),
              f"--force={force!r}", "--steps", steps, "--digits", 17, *extra)
    rows = list(csv.reader(io.StringIO(out)))
    return np.array(rows[1:], dtype=float)[:, 1:]  # drop t


def model(name):
    return os.path.join(ARGS.models, name)


class Steps(unittest.TestCase):
    def check_against_simulate(self, links, steps, **options):
        env = nlinkrl.VectorEnv(links=links, num_envs=3, seed=1, autoreset=False, time_limit=False, **options)
        env.reset()
        d = env.state_dim
        rng = np.random.default_rng(links)
        env.states[:] = rng.uniform(-0.04, 0.04, size=(3, d))
        start = env.states.copy()
        actions = np.array([0.25, -0.6, 0.0])
        got = [env.step(actions)[0] for _ in range(steps)]
        sim_flags = {k: v for k, v in options.items() if k in ("friction", "integrator", "friction_law")}
        for k in range(3):
            want = simulate(links, start[k], actions[k] * env.force_max, steps, **sim_flags)
            mine = np.array([g[k] for g in got])
            np.testing.assert_allclose(mine, want[1:], rtol=0, atol=1e-12)
            np.testing.assert_array_equal(want[0], start[k])

    def test_rk4_1_2_3_links(self):
        for links in (1, 2, 3):
            with self.subTest(links=links):
                self.check_against_simulate(links, 40)

    def test_friction_and_generalized_alpha(self):
        self.check_against_simulate(2, 30, friction=0.05, integrator="generalized-alpha")

    def test_actions_are_clipped_to_plus_minus_one(self):
        a = nlinkrl.VectorEnv(links=1, num_envs=2, seed=3)
        b = nlinkrl.VectorEnv(links=1, num_envs=2, seed=3)
        a.reset(), b.reset()
        np.testing.assert_array_equal(a.step(np.array([5.0, -7.0]))[0], b.step(np.array([1.0, -1.0]))[0])


class Resets(unittest.TestCase):
    def test_a_function_of_the_seed(self):
        first = nlinkrl.VectorEnv(links=2, num_envs=8, seed=11).reset()[0]
        again = nlinkrl.VectorEnv(links=2, num_envs=8, seed=11).reset()[0]
        other = nlinkrl.VectorEnv(links=2, num_envs=8, seed=12).reset()[0]
        np.testing.assert_array_equal(first, again)
        self.assertFalse(np.array_equal(first, other))
        env = nlinkrl.VectorEnv(links=2, num_envs=8, seed=0)
        env.reset()
        env.step(np.zeros(8))
        np.testing.assert_array_equal(env.reset(seed=11)[0], first)
        self.assertFalse(np.array_equal(env.reset()[0], first))  # no seed: the stream continues
        self.assertTrue(np.all(np.abs(first) <= 0.05))  # x_init of the 2-link task

    def test_the_same_as_eval_tests(self):
        # `animate --seed S` starts from test 1 of `eval --seed S`: the env's first copy.
        with tempfile.TemporaryDirectory() as tmp:
            traj = os.path.join(tmp, "t.csv")
            cli("animate", model("ppo_1link.pt"), "--seed", 77, "--seconds", 0.2, "--fps", 10,
                "--out", os.path.join(tmp, "a.gif"), "--trajectory", traj)
            first = np.loadtxt(traj, delimiter=",", skiprows=1)[0, 1:-1]
        p = nlinkrl.load_policy(model("ppo_1link.pt"))
        obs = nlinkrl.VectorEnv(**p.env_options, num_envs=5, seed=77).reset()[0]
        np.testing.assert_array_equal(obs[0], first)


class Flags(unittest.TestCase):
    def test_truncation_at_the_time_limit_and_autoreset(self):
        env = nlinkrl.VectorEnv(links=1, num_envs=4, seed=5, max_episode_steps=6, autoreset_mode="same-step")
        ref = nlinkrl.VectorEnv(links=1, num_envs=4, seed=5, max_episode_steps=6, autoreset=False)
        env.reset(), ref.reset()
        for step in range(1, 7):
            obs, r, term, trunc, infos = env.step(np.zeros(4))
            robs = ref.step(np.zeros(4))[0]
            self.assertFalse(term.any())
            if step < 6:
                self.assertFalse(trunc.any())
                self.assertNotIn("final_obs", infos)
                np.testing.assert_array_equal(obs, robs)
        self.assertTrue(trunc.all())
        self.assertTrue(infos["_final_obs"].all())
        np.testing.assert_array_equal(infos["final_obs"], robs)
        self.assertTrue(np.all(np.abs(obs) <= 0.05))  # fresh reset states
        self.assertFalse(np.array_equal(obs, robs))
        np.testing.assert_array_equal(env.episode_steps, np.zeros(4))

    def test_no_truncation_without_the_time_limit(self):
        env = nlinkrl.VectorEnv(links=1, num_envs=2, seed=5, max_episode_steps=6, time_limit=False)
        env.reset()
        for _ in range(20):
            _, _, term, trunc, _ = env.step(np.zeros(2))
            self.assertFalse(trunc.any())

    def test_termination_beyond_chi_x_and_the_reward(self):
        env = nlinkrl.VectorEnv(links=1, num_envs=2, seed=5, autoreset_mode="same-step")
        env.reset()
        env.states[:] = np.array([[1.19, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
        obs, r, term, trunc, infos = env.step(np.zeros(2))
        self.assertEqual(list(term), [True, False])
        self.assertEqual(list(trunc), [False, False])
        self.assertEqual(list(infos["_final_obs"]), [True, False])
        self.assertGreater(infos["final_obs"][0, 0], 1.2)
        self.assertEqual(r[1], 1.0)  # Eq. 1 at the upright equilibrium

    def test_assistance_holds_the_pendulum_up(self):
        free = nlinkrl.VectorEnv(links=1, num_envs=1, seed=2, autoreset=False, time_limit=False)
        held = nlinkrl.VectorEnv(links=1, num_envs=1, seed=2, autoreset=False, time_limit=False)
        held.set_assistance([0.0, 20.0], zeta=0.1)
        k, d = held.spring_dampers
        np.testing.assert_array_equal(k, [0.0, 20.0])
        np.testing.assert_allclose(d, [0.0, 2.0])
        for e in (free, held):
            e.reset()
            e.states[:] = [[0.0, 0.05, 0.0, 0.0]]
        for _ in range(200):
            f = free.step(np.zeros(1))[0]
            h = held.step(np.zeros(1))[0]
        self.assertGreater(abs(f[0, 1]), 0.5)  # fell
        self.assertLess(abs(h[0, 1]), 0.05)    # held (and damped)
        held.set_assistance([0.0, 0.0])
        self.assertEqual(list(held.spring_dampers[0]), [0.0, 0.0])

    def test_spaces(self):
        env = nlinkrl.VectorEnv(links=3, num_envs=5)
        self.assertEqual(env.observation_space.shape, (5, 8))
        self.assertEqual(env.single_observation_space.shape, (8,))
        self.assertEqual(env.action_space.shape, (5, 1))
        self.assertEqual(float(env.single_action_space.low[0]), -1.0)
        self.assertEqual(float(env.single_action_space.high[0]), 1.0)
        obs = env.reset()[0]
        self.assertEqual(obs.shape, (5, 8))
        self.assertEqual(obs.dtype, np.float64)
        self.assertTrue(obs.flags.c_contiguous)


class Policies(unittest.TestCase):
    def test_forces_equal_eval_dump_actions(self):
        for name in ("ppo_1link.pt", "ppo_2link.pt", "lqr_3link.pt"):
            with self.subTest(policy=name), tempfile.TemporaryDirectory() as tmp:
                dump = os.path.join(tmp, "d.csv")
                cli("eval", model(name), "--tests", 1, "--n-eval", 4, "--dump-actions", dump, "--dump-count", 32)
                data = np.loadtxt(dump, delimiter=",", skiprows=1)
                p = nlinkrl.load_policy(model(name))
                self.assertTrue(p.fast, p.description)
                np.testing.assert_allclose(p(data[:, :-1]), data[:, -1], rtol=1e-8, atol=1e-6)
                slow = nlinkrl.load_policy(model(name), torchscript=True)
                self.assertFalse(slow.fast)
                np.testing.assert_allclose(slow(data[:, :-1]), data[:, -1], rtol=0, atol=1e-4)
                self.assertEqual(p(data[0, :-1]).shape, ())

    def test_shipped_policy_passes_as_in_eval(self):
        # The 2.3 protocol written out in Python on the module's env; `eval --json` must agree.
        for name, seed in (("ppo_1link.pt", 2024), ("ppo_2link.pt", 7)):
            with self.subTest(policy=name):
                want = json.loads(cli("eval", model(name), "--seed", seed, "--json", "--test-error", "positions"))
                p = nlinkrl.load_policy(model(name))
                opts = p.env_options
                n_test, n_eval, chi = want["tests"], want["n_eval"], want["max_test_error"]
                env = nlinkrl.VectorEnv(**opts, num_envs=n_test, seed=seed, autoreset=False)
                obs = env.reset()[0]
                q = p.links + 1
                error = np.zeros(n_test)
                blew = np.zeros(n_test, dtype=bool)
                for step in range(1, n_eval + 1):
                    obs = env.step(p(obs) / p.force_max)[0]
                    blew |= ~np.all(np.isfinite(obs), axis=1) | (np.max(np.abs(obs), axis=1) > 100)
                    if step >= 0.75 * n_eval:
                        error = np.maximum(error, np.max(np.abs(obs[:, :q]), axis=1))
                error[blew] = np.inf
                passed = int(np.sum(error < chi))
                self.assertEqual(passed, want["passed"])
                self.assertEqual(passed == n_test, want["pass"])
                wanted = np.array([np.inf if e is None else e for e in want["errors"]])
                np.testing.assert_allclose(error, wanted, rtol=1e-6, atol=1e-9)


class BadArguments(unittest.TestCase):
    def check(self, fn):
        with self.assertRaises(ValueError) as c:
            fn()
        message = str(c.exception)
        self.assertTrue(message, "empty message")
        self.assertNotIn("\n", message)
        return message

    def test_constructor(self):
        self.assertIn("links", self.check(lambda: nlinkrl.VectorEnv(links=0)))
        self.assertIn("num_envs", self.check(lambda: nlinkrl.VectorEnv(num_envs=0)))
        self.assertIn("seed", self.check(lambda: nlinkrl.VectorEnv(seed=-1)))
        self.assertIn("seed", self.check(lambda: nlinkrl.VectorEnv(seed=2 ** 64)))
        self.assertIn("frobnicate", self.check(lambda: nlinkrl.VectorEnv(frobnicate=1)))
        self.assertIn("friction_law", self.check(lambda: nlinkrl.VectorEnv(friction_law=3)))
        self.check(lambda: nlinkrl.VectorEnv(friction_law="cubic"))
        self.check(lambda: nlinkrl.VectorEnv(integrator="euler"))
        self.check(lambda: nlinkrl.VectorEnv(length_scale=-1.0))
        self.check(lambda: nlinkrl.VectorEnv(time_limit=1))
        self.check(lambda: nlinkrl.VectorEnv(cart_mass="heavy"))

    def test_step_and_assistance(self):
        env = nlinkrl.VectorEnv(links=2, num_envs=4)
        self.assertIn("reset", self.check(lambda: env.step(np.zeros(4))))
        env.reset()
        self.assertIn("shape", self.check(lambda: env.step(np.zeros(3))))
        self.assertIn("finite", self.check(lambda: env.step(np.array([0, np.nan, 0, 0]))))
        self.check(lambda: env.set_assistance([1.0, 2.0]))           # needs 3 values
        self.check(lambda: env.set_assistance([1.0, -2.0, 0.0]))     # negative
        self.check(lambda: env.set_assistance([1.0, 2.0, 0.0], zeta=float("nan")))
        self.check(lambda: env.reset(options={"x": 1}))

    def test_policies(self):
        self.check(lambda: nlinkrl.load_policy("/nonexistent/policy.pt"))
        with tempfile.NamedTemporaryFile(suffix=".pt") as f:
            f.write(b"not a policy")
            f.flush()
            self.check(lambda: nlinkrl.load_policy(f.name))
        p = nlinkrl.load_policy(model("ppo_1link.pt"))
        self.assertIn("shape", self.check(lambda: p(np.zeros((3, 6)))))


class Threads(unittest.TestCase):
    """One object used from two threads gives what one thread would (calls are serialised)."""

    def run_threads(self, work, n=2):
        barrier = threading.Barrier(n)
        errors = []

        def run(i):
            barrier.wait()
            try:
                work(i)
            except Exception as e:  # noqa: BLE001
                errors.append(e)

        threads = [threading.Thread(target=run, args=(i,)) for i in range(n)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(errors, [])

    def test_one_policy_from_two_threads(self):
        p = nlinkrl.load_policy(model("ppo_2link.pt"))
        rng = np.random.default_rng(0)
        batches = [rng.uniform(-0.05, 0.05, size=(int(rng.integers(1, 40)), 6)) for _ in range(400)]
        want = [p(b) for b in batches]
        got = [None] * len(batches)

        def work(i):
            for j in range(i, len(batches), 2):
                got[j] = p(batches[j])

        self.run_threads(work)
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)

    def test_one_env_from_two_threads(self):
        env = nlinkrl.VectorEnv(links=2, num_envs=64, seed=1, time_limit=False, autoreset_mode="disabled")
        ref = nlinkrl.VectorEnv(links=2, num_envs=64, seed=1, time_limit=False, autoreset_mode="disabled")
        env.reset(), ref.reset()
        self.run_threads(lambda i: [env.step(np.zeros(64)) for _ in range(200)])
        for _ in range(400):
            want = ref.step(np.zeros(64))[0]
        np.testing.assert_array_equal(env.episode_steps, np.full(64, 400))  # no step lost
        np.testing.assert_array_equal(env.states, want)


class ArgumentHandling(unittest.TestCase):
    """One line, the right type; nothing accepted in silence."""

    def check(self, fn, kind=ValueError):
        with self.assertRaises(kind) as c:
            fn()
        message = str(c.exception)
        self.assertTrue(message)
        self.assertNotIn("\n", message)
        return message

    def test_wrong_types_are_one_line_type_errors(self):
        env = nlinkrl.VectorEnv(links=1, num_envs=3)
        env.reset()
        p = nlinkrl.load_policy(model("ppo_1link.pt"))
        for fn in (lambda: nlinkrl.VectorEnv(num_envs=2.5), lambda: nlinkrl.VectorEnv(num_envs="4"),
                   lambda: nlinkrl.VectorEnv(num_envs=True), lambda: nlinkrl.VectorEnv(links=1.0),
                   lambda: nlinkrl.VectorEnv(seed=1.5), lambda: nlinkrl.VectorEnv(substeps=True),
                   lambda: env.step("a"), lambda: env.step(None), lambda: env.step(np.array([1, 2, 3], dtype=object)),
                   lambda: env.step(np.array([1j, 0, 0])), lambda: nlinkrl.load_policy(None),
                   lambda: nlinkrl.load_policy(3), lambda: nlinkrl.load_policy(model("ppo_1link.pt"), torchscript=1),
                   lambda: p("abc"), lambda: env.set_assistance("ab"), lambda: env.reset(options=[1])):
            self.assertIsInstance(self.check(fn, TypeError), str)
        self.assertTrue(issubclass(nlinkrl.ArgumentTypeError, ValueError))

    def test_out_of_range(self):
        self.assertIn("links", self.check(lambda: nlinkrl.VectorEnv(links=2 ** 40)))
        self.assertIn("num_envs", self.check(lambda: nlinkrl.VectorEnv(num_envs=2 ** 70)))
        self.assertIn("x_init", self.check(lambda: nlinkrl.VectorEnv(x_init=1e308)))
        self.assertIn("x_init", self.check(lambda: nlinkrl.VectorEnv(x_init=float("inf"))))
        self.check(lambda: nlinkrl.VectorEnv(gravity=float("nan")))

    def test_masked_arrays_refused(self):
        env = nlinkrl.VectorEnv(links=1, num_envs=3)
        env.reset()
        masked = np.ma.masked_array([0.1, 5.0, 0.1], mask=[False, True, False])
        self.assertIn("masked", self.check(lambda: env.step(masked), TypeError))
        p = nlinkrl.load_policy(model("ppo_1link.pt"))
        self.check(lambda: p(np.ma.masked_array(np.zeros((2, 4)), mask=True)), TypeError)

    def test_numpy_integers_accepted(self):
        env = nlinkrl.VectorEnv(links=np.int64(2), num_envs=np.int32(3), seed=np.uint64(7))
        self.assertEqual((env.links, env.num_envs), (2, 3))

    def test_policy_paths_nan_states_and_clamped_forces(self):
        import pathlib
        path = pathlib.Path(model("ppo_1link.pt"))
        fast, slow = nlinkrl.load_policy(path), nlinkrl.load_policy(path, torchscript=True)
        self.assertEqual(fast.path, str(path))
        self.assertIn("finite", self.check(lambda: fast(np.array([0.0, np.nan, 0.0, 0.0]))))
        self.assertIn("finite", self.check(lambda: slow(np.array([[0.0, 0.0, np.inf, 0.0]]))))
        # Far outside anything trained on, the TorchScript module's output is clamped too.
        huge = np.array([[1e6, -1e6, 1e6, 1e6], [-1e6, 1e6, -1e6, -1e6]])
        for p in (fast, slow):
            self.assertTrue(np.all(np.abs(p(huge)) <= p.force_max), p(huge))

    def test_step_after_close(self):
        env = nlinkrl.VectorEnv(links=1, num_envs=2)
        env.reset()
        env.close()
        self.assertIn("closed", self.check(lambda: env.step(np.zeros(2))))
        self.assertIn("closed", self.check(lambda: env.reset()))


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    ap.add_argument("--nlinkrl", required=True)
    ap.add_argument("--models", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0], *rest], verbosity=2)


if __name__ == "__main__":
    main()
