#!/usr/bin/python3
"""ctest python_gymnasium_1_0 / python_gymnasium_1_3: nlinkrl under the real Gymnasium (and,
with 1.0, Stable-Baselines3): the libraries from --thirdparty (unmodified release sources) or
else the user's own installation; one 'skipped' line and exit 77 when neither is there.

  tests/python/test_gymnasium.py --gymnasium 1.0.0 --thirdparty ../shared/thirdparty/python

Expected numbers are counted by hand from the raw nlinkrl.VectorEnv (the definitions of an
episode's length and return, the running mean/variance formulas), never taken from the
wrappers under test."""
import argparse
import os
import pickle
import subprocess
import sys
import tempfile
import unittest
import warnings

ap = argparse.ArgumentParser()
ap.add_argument("--gymnasium", required=True, help="1.0.0 or 1.3.0")
ap.add_argument("--thirdparty", default="")
ap.add_argument("--sb3", action="store_true", help="also the Stable-Baselines3 checks (with Gymnasium 1.0)")
ARGS, REST = ap.parse_known_args()
SHIMS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "shims")
gym_dir = os.path.join(ARGS.thirdparty, f"gymnasium-{ARGS.gymnasium}")
sb3_dir = os.path.join(ARGS.thirdparty, "stable-baselines3-2.4.1")
if ARGS.thirdparty and os.path.isdir(gym_dir):
    sys.path.insert(0, gym_dir)
    if ARGS.sb3 and os.path.isdir(sb3_dir):
        sys.path.insert(0, sb3_dir)
try:
    import gymnasium
except ImportError:
    print(f"test_gymnasium.py: skipped: no {gym_dir} and no installed gymnasium")
    sys.exit(77)
if not gymnasium.__version__.startswith(ARGS.gymnasium.rsplit(".", 1)[0]):
    print(f"test_gymnasium.py: skipped: gymnasium {gymnasium.__version__} is installed, not {ARGS.gymnasium}")
    sys.exit(77)

import numpy as np  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

import nlinkrl  # noqa: E402  (registers the environments)
import nlinkrl.gym  # noqa: E402

ID = "nlinkrl/CartPendulum-v0"


def hand_count_next_step(obs_steps):
    """Episode (length, return) per copy from raw next-step outputs: a step after a done step is
    the reset step (not part of any episode); every other step adds 1 and its reward."""
    k = obs_steps[0][1].shape[0]
    prev = np.zeros(k, dtype=bool)
    length, ret = np.zeros(k, dtype=int), np.zeros(k)
    episodes = []  # (step index, copy, length, return)
    for i, (_, r, te, tr) in enumerate(obs_steps):
        for c in range(k):
            if prev[c]:
                length[c], ret[c] = 0, 0.0
                continue
            length[c] += 1
            ret[c] += r[c]
        done = te | tr
        for c in np.flatnonzero(done):
            episodes.append((i, c, int(length[c]), float(ret[c])))
        prev = done
    return episodes


class RunningMeanStd:
    """Chan et al.'s parallel mean/variance update, from count 1e-4, mean 0, var 1."""

    def __init__(self, shape):
        self.mean, self.var, self.count = np.zeros(shape), np.ones(shape), 1e-4

    def update(self, batch):
        bm, bv, bc = np.mean(batch, axis=0), np.var(batch, axis=0), batch.shape[0]
        delta, tot = bm - self.mean, self.count + bc
        m2 = self.var * self.count + bv * bc + delta ** 2 * self.count * bc / tot
        self.mean, self.var, self.count = self.mean + delta * bc / tot, m2 / tot, tot


def staggered_env(**kw):
    """4 copies, 1 link, episodes of 5 steps, copy 0 starting where it terminates at once."""
    return dict(links=1, num_envs=4, seed=3, max_episode_steps=5, **kw)


STAGGER = np.array([[1.19, 0.0, 2.0, 0.0], [0.01, 0.0, 0.0, 0.0], [0.0, 0.02, 0.0, 0.0], [0.0, -0.02, 0.0, 0.1]])


def actions_for(step, k=4):
    return (np.sin(np.arange(k) + 0.7 * step) * 0.5).reshape(k, 1)


def raw_run(steps, transform=None):
    env = nlinkrl.VectorEnv(**staggered_env())
    env.reset(seed=3, options={"states": STAGGER})
    out = []
    for i in range(steps):
        a = actions_for(i)
        obs, r, te, tr, _ = env.step(transform(a) if transform else a)
        out.append((obs, r, te, tr))
    return out


class Checkers(unittest.TestCase):
    def test_gymnasium_check_env(self):
        for links in (1, 2):
            with self.subTest(links=links), warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                env = gymnasium.make(ID, links=links, render_mode="rgb_array")
                check_env(env.unwrapped)
                other = [str(x.message) for x in w if "infinity" not in str(x.message)]
                self.assertEqual(other, [])  # only "the Box is unbounded", which it is

    def test_make_and_make_vec_1_to_4_links(self):
        for links in (1, 2, 3, 4):
            with self.subTest(links=links):
                d = 2 * links + 2
                env = gymnasium.make(ID, links=links)
                self.assertIsInstance(env.unwrapped, gymnasium.Env)
                obs, info = env.reset(seed=7)
                self.assertEqual(obs.shape, (d,))
                self.assertTrue(env.observation_space.contains(obs))
                obs2, r, te, tr, info = env.step(env.action_space.sample())
                self.assertEqual((obs2.shape, type(r), type(te), type(tr)), ((d,), float, bool, bool))
                alias = gymnasium.make(f"nlinkrl/CartPendulum{links}Link-v0")
                np.testing.assert_array_equal(alias.reset(seed=7)[0], obs)
                for mode in ("vector_entry_point", "sync"):
                    envs = gymnasium.make_vec(ID, num_envs=3, links=links, vectorization_mode=mode)
                    self.assertIsInstance(envs, gymnasium.vector.VectorEnv)
                    o, _ = envs.reset(seed=[7, 8, 9])
                    self.assertEqual(o.shape, (3, d))
                    np.testing.assert_array_equal(o[0], obs)  # copy k seeded with seed[k] = a single env's start
                    o, r, te, tr, _ = envs.step(envs.action_space.sample())
                    self.assertEqual((o.shape, r.shape, te.shape), ((3, d), (3,), (3,)))
                    envs.close()

    def test_time_limit_semantics(self):
        env = gymnasium.make(ID, links=1)
        env.reset(seed=1)
        env.unwrapped._env.set_assistance([0.0, 30.0])  # a spring holds it up for the whole episode
        n = env.unwrapped._env.max_episode_steps
        for i in range(1, n + 1):
            _, _, te, tr, _ = env.step(np.zeros(1, np.float32))
            self.assertFalse(te)
            self.assertEqual(tr, i == n)
        free = gymnasium.make(ID, links=1, time_limit=False)
        free.reset(seed=1)
        self.assertFalse(any(free.step(np.zeros(1, np.float32))[3] for _ in range(n + 5)))
        short = gymnasium.make(ID, links=1, max_episode_steps=7)  # Gymnasium's TimeLimit on top
        short.reset(seed=1)
        self.assertEqual([short.step(np.zeros(1, np.float32))[3] for _ in range(7)], [False] * 6 + [True])


class Wrappers(unittest.TestCase):
    def vec(self, wrapper=None, **kw):
        env = nlinkrl.gym.CartPendulumVectorEnv(**staggered_env(**kw))
        if wrapper is not None:
            env = wrapper(env)
        env.reset(seed=3, options={"states": STAGGER})
        return env

    def test_autoreset_mode_declared(self):
        env = self.vec()
        mode = env.metadata["autoreset_mode"]
        if hasattr(gymnasium.vector, "AutoresetMode"):
            self.assertIs(mode, gymnasium.vector.AutoresetMode.NEXT_STEP)
            self.assertIs(self.vec(autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP).metadata["autoreset_mode"],
                          gymnasium.vector.AutoresetMode.SAME_STEP)
        else:
            self.assertEqual(mode, "NextStep")

    def test_record_episode_statistics_equals_a_hand_count(self):
        steps = 14
        want = hand_count_next_step(raw_run(steps))
        self.assertIn((0, 0, 1, want[0][3]), want)  # copy 0 terminates in its first step
        env = self.vec(gymnasium.wrappers.vector.RecordEpisodeStatistics)
        got = []
        for i in range(steps):
            _, _, _, _, infos = env.step(actions_for(i))
            if "episode" in infos:
                for c in np.flatnonzero(infos["_episode"]):
                    got.append((i, c, int(infos["episode"]["l"][c]), float(infos["episode"]["r"][c])))
        self.assertEqual([g[:3] for g in got], [w[:3] for w in want])
        np.testing.assert_allclose([g[3] for g in got], [w[3] for w in want], rtol=1e-12)
        lengths = sorted({w[2] for w in want})
        self.assertEqual(lengths, [1, 5])  # not [4, 5]: the reset step is no part of an episode

    def test_normalize_observation_equals_a_hand_count(self):
        raw = raw_run(8)
        env0 = nlinkrl.VectorEnv(**staggered_env())
        first = env0.reset(seed=3, options={"states": STAGGER})[0]
        rms = RunningMeanStd((4,))
        vec = nlinkrl.gym.CartPendulumVectorEnv(**staggered_env())
        env = gymnasium.wrappers.vector.NormalizeObservation(vec)
        got = env.reset(seed=3, options={"states": STAGGER})[0]
        rms.update(first)
        np.testing.assert_allclose(got, (first - rms.mean) / np.sqrt(rms.var + 1e-8), rtol=1e-6, atol=1e-9)
        for i, (obs, *_rest) in enumerate(raw):
            got = env.step(actions_for(i))[0]
            rms.update(obs)
            np.testing.assert_allclose(got, (obs - rms.mean) / np.sqrt(rms.var + 1e-8), rtol=1e-6, atol=1e-9)

    def test_normalize_reward_equals_a_hand_count(self):
        raw = raw_run(12)
        env = self.vec(lambda e: gymnasium.wrappers.vector.NormalizeReward(e, gamma=0.9))
        acc = np.zeros(4, dtype=np.float32)
        prev = np.zeros(4, dtype=bool)
        rms = RunningMeanStd(())
        for i, (_, r, te, tr) in enumerate(raw):
            got = env.step(actions_for(i))[1]
            if ARGS.gymnasium.startswith("1.0"):  # 1.0: every step, the reset steps' 0 included
                acc = acc * 0.9 * (1 - te) + r
                rms.update(acc)
            else:  # 1.1 on: next-step aware, the reset steps skipped
                active = ~prev
                acc[active] = acc[active] * 0.9 * (1 - te[active]) + r[active]
                if active.any():
                    rms.update(acc[active])
            prev = te | tr
            np.testing.assert_allclose(got, r / np.sqrt(rms.var + 1e-8), rtol=1e-6)

    def test_clip_and_rescale_action(self):
        clipped = gymnasium.wrappers.vector.ClipAction(self.vec())
        want = raw_run(6, transform=lambda a: np.clip(3 * a, -1, 1))
        for i in range(6):
            np.testing.assert_array_equal(clipped.step(3 * actions_for(i))[0], want[i][0])
        rescaled = gymnasium.wrappers.vector.RescaleAction(self.vec(), min_action=-4.0, max_action=4.0)
        want = raw_run(6)
        for i in range(6):
            np.testing.assert_allclose(rescaled.step(4 * actions_for(i))[0], want[i][0], rtol=0, atol=1e-12)

    def test_same_step_mode_final_obs(self):
        env = self.vec(autoreset_mode="same-step")
        raw = nlinkrl.VectorEnv(**staggered_env(autoreset_mode="disabled"))
        raw.reset(seed=3, options={"states": STAGGER})
        _, _, te, _, infos = env.step(actions_for(0))
        want = raw.step(actions_for(0))[0]
        self.assertEqual(list(te), [True, False, False, False])
        self.assertEqual(list(infos["_final_obs"]), [True, False, False, False])
        np.testing.assert_array_equal(infos["final_obs"][0], want[0])


class Api(unittest.TestCase):
    def test_seeding_and_options(self):
        env = gymnasium.make(ID, links=2)
        a = env.reset(seed=11)[0]
        self.assertTrue(np.array_equal(a, env.reset(seed=11)[0]))
        start = np.array([0.01, 0.02, -0.01, 0.0, 0.0, 0.0])
        np.testing.assert_array_equal(env.reset(options={"state": start})[0], start)
        one = nlinkrl.VectorEnv(links=2, num_envs=1, seed=11).reset()[0][0]
        np.testing.assert_array_equal(a, one)  # a single env's start = the 1-copy batch's = eval's test 1
        vec = nlinkrl.gym.CartPendulumVectorEnv(num_envs=3, links=2)
        o = vec.reset(seed=[11, None, 12])[0]
        np.testing.assert_array_equal(o[0], a)
        self.assertFalse(np.array_equal(o[2], a))
        o2 = vec.reset(options={"reset_mask": np.array([False, True, False])})[0]
        np.testing.assert_array_equal(o2[[0, 2]], o[[0, 2]])
        self.assertFalse(np.array_equal(o2[1], o[1]))
        with self.assertRaises(ValueError):
            vec.reset(seed=[1, 2])

    def test_spaces_are_gymnasium_boxes(self):
        env = nlinkrl.VectorEnv(links=1, num_envs=5)
        self.assertIsInstance(env.action_space, gymnasium.spaces.Box)
        env.action_space.seed(1)
        a = env.action_space.sample()
        self.assertEqual(a.shape, (5, 1))
        self.assertTrue(env.action_space.contains(a))

    def test_pickle_and_cloudpickle(self):
        import cloudpickle
        for dumps in (pickle.dumps, cloudpickle.dumps):
            single = gymnasium.make(ID, links=2)
            single.reset(seed=4)
            single.step(np.array([0.5], np.float32))
            copy = pickle.loads(dumps(single))
            for _ in range(5):
                np.testing.assert_array_equal(single.step(np.array([0.2], np.float32))[0],
                                              copy.step(np.array([0.2], np.float32))[0])
            vec = nlinkrl.gym.CartPendulumVectorEnv(num_envs=3, links=1, max_episode_steps=3)
            vec.reset(seed=2)
            vec.step(np.zeros((3, 1)))
            vcopy = pickle.loads(dumps(vec))
            for _ in range(7):  # through a next-step reset, which draws from the pickled stream
                np.testing.assert_array_equal(vec.step(np.full((3, 1), 0.1))[0], vcopy.step(np.full((3, 1), 0.1))[0])

    def test_async_vector_env(self):
        envs = gymnasium.make_vec(ID, num_envs=2, links=1, vectorization_mode="async")
        o, _ = envs.reset(seed=[5, 6])
        np.testing.assert_array_equal(o[0], nlinkrl.VectorEnv(links=1, seed=5).reset()[0][0])
        envs.step(np.zeros((2, 1), np.float32))
        envs.close()

    def test_close(self):
        env = gymnasium.make(ID)
        env.reset()
        env.close()
        with self.assertRaises(ValueError):
            env.unwrapped.step(np.zeros(1))
        vec = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point")
        vec.reset()
        vec.close()
        with self.assertRaises(ValueError):
            vec.step(np.zeros((2, 1)))


class Rendering(unittest.TestCase):
    def test_rgb_array(self):
        env = gymnasium.make(ID, links=3, render_mode="rgb_array")
        env.reset(seed=0)
        frame = env.render()
        self.assertEqual((frame.shape, frame.dtype), ((400, 600, 3), np.uint8))
        env.step(np.ones(1, np.float32))
        env.unwrapped.state[1] = 0.5  # a leaning first link moves pixels
        self.assertGreater(np.sum(np.any(env.render() != frame, axis=2)), 100)
        with self.assertRaises(ValueError):
            nlinkrl.gym.CartPendulumEnv(render_mode="human")  # (gymnasium.make wraps rgb_array in HumanRendering)

    def test_record_video_frame_count(self):
        # Gymnasium's RecordVideo writes through moviepy, which is not a Debian package: the
        # tests put a stand-in for moviepy's ImageSequenceClip on the path (tests/python/shims,
        # ffmpeg underneath) when moviepy itself is not importable.
        try:
            import moviepy  # noqa: F401
        except ImportError:
            sys.path.insert(0, SHIMS)
        with tempfile.TemporaryDirectory() as tmp:
            env = gymnasium.make(ID, links=1, render_mode="rgb_array", max_episode_steps=60)
            folder = os.path.join(tmp, "videos")
            env = gymnasium.wrappers.RecordVideo(env, folder, episode_trigger=lambda e: e == 0, disable_logger=True)
            env.reset(seed=0)
            steps = 0
            while True:
                steps += 1
                if any(env.step(np.zeros(1, np.float32))[2:4]):
                    break
            env.close()
            videos = [f for f in os.listdir(folder) if f.endswith(".mp4")]
            self.assertEqual(len(videos), 1, os.listdir(folder))
            frames = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                                     "-show_entries", "stream=nb_read_frames", "-of", "csv=p=0",
                                     os.path.join(folder, videos[0])], capture_output=True, text=True, check=True)
            self.assertEqual(int(frames.stdout.strip()), steps + 1)  # the reset frame and one per step


def main():
    unittest.main(argv=[sys.argv[0], *REST], verbosity=2)


if __name__ == "__main__":
    main()
