#!/usr/bin/python3
"""ctest python_examples: each script in examples/python runs and prints its one-line result
(train_sb3.py prints one 'skipped' line when stable_baselines3 is not importable)."""
import argparse
import os
import subprocess
import sys

ap = argparse.ArgumentParser()
ap.add_argument("--examples", required=True)
ap.add_argument("--models", required=True)
a = ap.parse_args()
checks = {"random_rollout.py": ([], "mean return per copy"),
          "policy_rollout.py": ([os.path.join(a.models, "ppo_2link.pt")], "0 of 16 copies fell"),
          "train_sb3.py": (["--timesteps", "2000"], "")}
failed = 0
for script, (args, needle) in checks.items():
    done = subprocess.run([sys.executable, os.path.join(a.examples, script), *args], capture_output=True, text=True)
    out = done.stdout.strip()
    ok = done.returncode == 0 and needle in out and len(out.splitlines()) == 1
    print(f"{'ok  ' if ok else 'FAIL'} {script}: {out or done.stderr.strip()}")
    failed += not ok
sys.exit(1 if failed else 0)
