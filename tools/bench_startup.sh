#!/usr/bin/env bash
# Start-up cost of the commands that need no LibTorch, before and after it moved into its
# plugin: `nlinkrl --version`, `eval models/ppo_2link.pt`, `train --links 1 --seed 0` (whole
# process, its export included) and `python3 -c "import nlinkrl"`. Runs the two sides in
# turn (so a drift of the machine's speed hits both), RUNS times each, and prints the median
# wall time, the fastest run and the median peak memory (max RSS) of every command.
#
#   tools/bench_startup.sh BEFORE_BINARY AFTER_BINARY [RUNS]
#   tools/bench_startup.sh /work/base/build/nlinkrl build/nlinkrl 11
#
# The Python module of each side is the one beside its binary (build/python), or the folder
# in $BEFORE_PYTHONPATH / $AFTER_PYTHONPATH.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
before="${1:?usage: tools/bench_startup.sh BEFORE_BINARY AFTER_BINARY [RUNS]}"
after="${2:?usage: tools/bench_startup.sh BEFORE_BINARY AFTER_BINARY [RUNS]}"
runs="${3:-11}"
before_py="${BEFORE_PYTHONPATH:-$(dirname "$before")/python}"
after_py="${AFTER_PYTHONPATH:-$(dirname "$after")/python}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$root"
/usr/bin/python3 - "$before" "$after" "$runs" "$before_py" "$after_py" "$work" <<'PY'
import os, statistics, subprocess, sys, time

before, after, runs, before_py, after_py, work = sys.argv[1], sys.argv[2], int(sys.argv[3]), *sys.argv[4:]
sides = {"before": (before, before_py), "after": (after, after_py)}
commands = [
    ("nlinkrl --version", lambda b, py, i: ([b, "--version"], None)),
    ("nlinkrl eval models/ppo_2link.pt", lambda b, py, i: ([b, "eval", "models/ppo_2link.pt"], None)),
    ("nlinkrl train --links 1 --seed 0",
     lambda b, py, i: ([b, "train", "--links", "1", "--seed", "0", "--quiet", "--out", f"{work}/{os.getpid()}_{i}_{b.replace('/', '_')}"], None)),
    ('python3 -c "import nlinkrl"', lambda b, py, i: (["/usr/bin/python3", "-c", "import nlinkrl"], py)),
]


def once(argv, pythonpath):
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    t0 = time.perf_counter()
    p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        sys.exit(f"bench_startup: {' '.join(argv)} failed ({p.returncode}): {p.stderr.read().decode()[-500:]}")
    return wall, usage.ru_maxrss / 1024


print(f"{runs} runs per command and side, medians (fastest run); peak memory = median max RSS")
print(f"before: {before}  (Python: {before_py})\nafter:  {after}  (Python: {after_py})\n")
print("| command | before | after | ratio | memory before | memory after |")
print("|---|---|---|---|---|---|")
for name, make in commands:
    times = {s: [] for s in sides}
    mem = {s: [] for s in sides}
    once(*make(sides["before"][0], sides["before"][1], -1))  # warm the page cache
    once(*make(sides["after"][0], sides["after"][1], -1))
    for i in range(runs):
        for s, (binary, py) in sides.items():
            w, m = once(*make(binary, py, i))
            times[s].append(w)
            mem[s].append(m)
    b, a = statistics.median(times["before"]), statistics.median(times["after"])
    print(f"| `{name}` | {b:.3f} s ({min(times['before']):.3f}) | {a:.3f} s ({min(times['after']):.3f}) | "
          f"{b / a:.1f}x | {statistics.median(mem['before']):.0f} MB | {statistics.median(mem['after']):.0f} MB |")
PY
