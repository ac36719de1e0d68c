#!/usr/bin/python3
"""Steps per second of nlinkrl.VectorEnv from Python beside `nlinkrl bench env` (C++) and a
pure-numpy implementation of the same model (tools/reference/ppo_reference.py's RK4 and
CartPendulum), each run interleaved --runs times; medians, and per run the ratio to the
C++ figure of the same round (the machine is shared: its speed drifts between runs).

Rates are copy-steps (one copy advanced by 0.02 s) per second of the thread's CPU time, the
clock Google Benchmark's rate counters use, so the ratios compare like with like.

  PYTHONPATH=build/python /usr/bin/python3 tools/bench_python.py --nlinkrl build/nlinkrl [--links 1] [--runs 5]

--gymnasium (Gymnasium and SB3 importable, e.g. from ../shared/thirdparty/python): SB3's
collect_rollouts on nlinkrl.sb3.VecEnv against SB3 on the numpy reference env (64 copies),
gymnasium.make_vec's next-step env at 1024 copies against `nlinkrl bench env`, and one
gymnasium.make env against the reference's CartPendulum."""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

import nlinkrl

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, os.path.join(ROOT, "tools", "reference"))
import ppo_reference as ref  # noqa: E402


def timed(step, copies, seconds):
    """Copy-steps per CPU second of calling step() for at least `seconds`."""
    n, t0 = 0, time.thread_time()
    while True:
        for _ in range(16):
            step()
        n += 16
        dt = time.thread_time() - t0
        if dt >= seconds:
            return n * copies / dt


def python_rate(links, copies, seconds):
    env = nlinkrl.VectorEnv(links=links, num_envs=copies, seed=1)
    env.reset()
    actions = np.random.default_rng(7).uniform(-1, 1, size=(256, copies))
    row = [0]

    def step():
        env.step(actions[row[0]])
        row[0] = (row[0] + 1) & 255

    return timed(step, copies, seconds)


def numpy_batched_rate(links, copies, seconds):
    """The reference's batched RK4 plus reward, flags and resets, vectorised over the copies."""
    task, deriv = ref.TASKS[links], ref.model(links)
    rng = np.random.default_rng(1)
    s = rng.uniform(-0.05, 0.05, size=(copies, 2 * links + 2))
    steps = np.zeros(copies, dtype=int)
    forces = np.random.default_rng(7).uniform(-1, 1, size=(256, copies)) * task["f_max"]
    row = [0]

    def step():
        nonlocal s
        s = ref.rk4(s, forces[row[0]], deriv, task["substeps"])
        row[0] = (row[0] + 1) & 255
        steps[:] += 1
        x, phi = s[:, 0], s[:, 1:links + 1]
        tip = x - ref.L * np.sum(np.sin(np.cumsum(phi, axis=1)), axis=1)
        _ = (1 - task["w_p"] * np.abs(tip) / task["chi_x"]
             - (1 - task["w_p"]) * np.sum(np.abs(phi), axis=1) / (links * task["chi_phi"]))
        done = (np.abs(x) > task["chi_x"]) | np.any(np.abs(phi) > task["chi_phi"], axis=1) | (steps >= task["max_steps"])
        if done.any():
            s[done] = rng.uniform(-0.05, 0.05, size=(int(done.sum()), s.shape[1]))
            steps[done] = 0

    return timed(step, copies, seconds)


def numpy_objects_rate(links, copies, seconds):
    """The reference's CartPendulum as written: one object per copy, stepped in a loop."""
    rng = np.random.default_rng(1)
    envs = [ref.CartPendulum(rng, links) for _ in range(copies)]
    actions = np.random.default_rng(7).uniform(-1, 1, size=(256, copies))
    row = [0]

    def step():
        a = actions[row[0]]
        for k, e in enumerate(envs):
            _, _, term, trunc = e.step(a[k])
            if term or trunc:
                e.reset()
        row[0] = (row[0] + 1) & 255

    return timed(step, copies, seconds)


def cpp_rates(binary, links, min_time):
    cmd = [binary, "bench", "env", "--json", "--repetitions", "3", "--min-time", str(min_time),
           "--filter", f"env/nlinkrl/links:{links}/copies:"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"bench_python.py: {' '.join(cmd)} failed: {done.stderr.strip()}")
    rates = {}
    for line in done.stdout.splitlines():
        j = json.loads(line)
        if j.get("impl") == "nlinkrl":
            rates[j["copies"]] = j["steps_per_s"]
    return rates


def make_vec_rate(links, copies, seconds):
    """gymnasium.make_vec(..., vectorization_mode="vector_entry_point"), next-step autoreset."""
    import gymnasium
    env = gymnasium.make_vec("nlinkrl/CartPendulum-v0", num_envs=copies, links=links,
                             vectorization_mode="vector_entry_point")
    env.reset(seed=1)
    actions = np.random.default_rng(7).uniform(-1, 1, size=(256, copies, 1))
    row = [0]

    def step():
        env.step(actions[row[0]])
        row[0] = (row[0] + 1) & 255

    return timed(step, copies, seconds)


def single_env_rates(links, seconds):
    """Steps per CPU second of gymnasium.make's env (with its default wrappers) and of the
    reference's numpy CartPendulum, random actions, reset at episode ends."""
    import gymnasium
    env = gymnasium.make("nlinkrl/CartPendulum-v0", links=links)
    env.reset(seed=1)
    actions = np.random.default_rng(7).uniform(-1, 1, size=(256, 1)).astype(np.float32)
    row = [0]

    def step():
        _, _, te, tr, _ = env.step(actions[row[0]])
        if te or tr:
            env.reset()
        row[0] = (row[0] + 1) & 255

    ours = timed(step, 1, seconds)
    theirs = numpy_objects_rate(links, 1, seconds)
    return ours, theirs


class _ReferenceGymEnv:
    """The reference's numpy CartPendulum as a gymnasium.Env (for SB3 on it)."""

    @staticmethod
    def make(links, seed):
        import gymnasium

        class Env(gymnasium.Env):
            def __init__(self):
                self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (2 * links + 2,), np.float32)
                self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)
                self.env = ref.CartPendulum(np.random.default_rng(seed), links)

            def reset(self, *, seed=None, options=None):
                super().reset(seed=seed)
                return self.env.reset().astype(np.float32), {}

            def step(self, action):
                obs, r, te, tr = self.env.step(float(np.asarray(action).reshape(-1)[0]))
                return obs.astype(np.float32), float(r), bool(te), bool(tr), {}

        return Env()


def sb3_collect_rates(links, copies, seconds):
    """Copy-steps per CPU second of SB3's PPO.collect_rollouts on nlinkrl.sb3.VecEnv and on a
    DummyVecEnv of the reference's numpy env (the same policy network, one thread)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import DummyVecEnv

    import nlinkrl.sb3
    torch.set_num_threads(1)
    rates = []
    for venv in (nlinkrl.sb3.VecEnv(links=links, num_envs=copies, seed=1),
                 DummyVecEnv([lambda i=i: _ReferenceGymEnv.make(links, i) for i in range(copies)])):
        n_steps = max(8, 2048 // copies)
        model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=64, seed=1, device="cpu")
        model._setup_learn(10 ** 9, CallbackList([]))
        cb = CallbackList([])
        cb.init_callback(model)
        n, t0 = 0, time.thread_time()
        while time.thread_time() - t0 < seconds:
            model.collect_rollouts(model.env, cb, model.rollout_buffer, n_rollout_steps=n_steps)
            n += n_steps * copies
        rates.append(n / (time.thread_time() - t0))
    return rates


def gym_main(a):
    """--gymnasium: the Gymnasium/SB3 figures of docs/python.md (needs them importable)."""
    rows = []
    for run in range(a.runs):
        cpp = cpp_rates(a.nlinkrl, a.links, a.seconds / 3)[1024]
        vec = make_vec_rate(a.links, 1024, a.seconds)
        single, ref_single = single_env_rates(a.links, a.seconds)
        sb3_ours, sb3_ref = sb3_collect_rates(a.links, 64, a.seconds * 2)
        rows.append(dict(cpp_1024=cpp, make_vec_1024=vec, single=single, ref_single=ref_single,
                         sb3_ours_64=sb3_ours, sb3_ref_64=sb3_ref))
        print(f"run {run + 1}/{a.runs} done", file=sys.stderr)
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    r_vec = [r["make_vec_1024"] / r["cpp_1024"] for r in rows]
    r_single = [r["single"] / r["ref_single"] for r in rows]
    r_sb3 = [r["sb3_ours_64"] / r["sb3_ref_64"] for r in rows]
    if a.json:
        print(json.dumps({"links": a.links, "runs": a.runs, "median": med, "runs_raw": rows}))
        return
    f = lambda lst: f"{statistics.median(lst):.2f}× ({min(lst):.2f}–{max(lst):.2f})"  # noqa: E731
    print(f"{a.links} link(s), {a.runs} interleaved runs, copy-steps per CPU second (medians; ratio: median of per-run ratios)")
    print("| what | nlinkrl | against | ratio |")
    print("|---|---|---|---|")
    print(f"| SB3 collect_rollouts, 64 copies | {med['sb3_ours_64'] / 1e3:.3g} k/s (nlinkrl.sb3.VecEnv) | "
          f"{med['sb3_ref_64'] / 1e3:.3g} k/s (DummyVecEnv of the numpy reference env) | {f(r_sb3)} |")
    print(f"| make_vec next-step, 1024 copies | {med['make_vec_1024'] / 1e6:.3g} M/s | "
          f"{med['cpp_1024'] / 1e6:.3g} M/s (`nlinkrl bench env`) | {f(r_vec)} |")
    print(f"| gymnasium.make, one env | {med['single'] / 1e3:.3g} k/s | "
          f"{med['ref_single'] / 1e3:.3g} k/s (numpy reference CartPendulum) | {f(r_single)} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gymnasium", action="store_true", help="the Gymnasium / SB3 figures instead")
    ap.add_argument("--nlinkrl", default=os.path.join(ROOT, "build", "nlinkrl"))
    ap.add_argument("--links", type=int, default=1, choices=sorted(ref.TASKS))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=1.0, help="CPU seconds per measurement")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if a.gymnasium:
        return gym_main(a)
    copies_list = (1, 64, 1024)
    rows = {k: [] for k in ("cpp", "python", "numpy_batched", "numpy_objects")}
    for run in range(a.runs):
        cpp = cpp_rates(a.nlinkrl, a.links, a.seconds / 3)
        rows["cpp"].append({k: cpp[k] for k in copies_list})
        rows["python"].append({k: python_rate(a.links, k, a.seconds) for k in copies_list})
        rows["numpy_batched"].append({k: numpy_batched_rate(a.links, k, a.seconds) for k in (1, 64, 1024)})
        rows["numpy_objects"].append({64: numpy_objects_rate(a.links, 64, a.seconds)})
        print(f"run {run + 1}/{a.runs} done", file=sys.stderr)
    med = {impl: {k: statistics.median(r[k] for r in runs) for k in runs[0]} for impl, runs in rows.items()}
    ratio = {k: [p[k] / c[k] for p, c in zip(rows["python"], rows["cpp"])] for k in copies_list}
    over_np = {k: [p[k] / n[k] for p, n in zip(rows["python"], rows["numpy_batched"])] for k in copies_list}
    over_obj = [p[64] / n[64] for p, n in zip(rows["python"], rows["numpy_objects"])]
    if a.json:
        print(json.dumps({"links": a.links, "runs": a.runs, "median": med, "runs_raw": rows}))
        return
    print(f"{a.links} link(s), {a.runs} interleaved runs, copy-steps per CPU second (median; ratio: median of per-run ratios)")
    print("| copies | C++ `bench env` | Python `VectorEnv.step` | Python / C++ | numpy batched | Python / numpy |")
    print("|---|---|---|---|---|---|")
    for k in copies_list:
        print(f"| {k} | {med['cpp'][k] / 1e6:.3g} M | {med['python'][k] / 1e6:.3g} M | "
              f"{statistics.median(ratio[k]):.0%} ({min(ratio[k]):.0%}–{max(ratio[k]):.0%}) | "
              f"{med['numpy_batched'][k] / 1e6:.3g} M | {statistics.median(over_np[k]):.0f}× |")
    print(f"numpy CartPendulum objects at 64 copies: {med['numpy_objects'][64] / 1e3:.3g} k/s; "
          f"Python module / that: {statistics.median(over_obj):.0f}×")


if __name__ == "__main__":
    main()
