#!/usr/bin/python3
"""Steps per second of nlinkrl.VectorEnv from Python beside `nlinkrl bench env` (C++) and a
pure-numpy implementation of the same model (tools/reference/ppo_reference.py's RK4 and
CartPendulum), each run interleaved --runs times; medians, and per run the ratio to the
C++ figure of the same round (the machine is shared: its speed drifts between runs).

Rates are copy-steps (one copy advanced by 0.02 s) per second of the thread's CPU time, the
clock Google Benchmark's rate counters use, so the ratios compare like with like.

  PYTHONPATH=build/python /usr/bin/python3 tools/bench_python.py --nlinkrl build/nlinkrl [--links 1] [--runs 5]"""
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nlinkrl", default=os.path.join(ROOT, "build", "nlinkrl"))
    ap.add_argument("--links", type=int, default=1, choices=sorted(ref.TASKS))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=1.0, help="CPU seconds per measurement")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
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
