#!/usr/bin/python3
"""ctest `python_tune`: tools/tune.py on a tiny study of 1-link trainings (2 seeds, a budget of
5120 timesteps, so nothing succeeds and a training takes a second or two).

  - the score is strictly lexicographic (successes, fresh sets, timesteps) on random cases;
  - bad input gives one line on stderr, exit 2, and writes nothing: missing binary, bad seed
    range, unknown key (judged by nlinkrl before any training), unreadable space file, a
    run that does not match the study;
  - the shipped tools/tune_space.toml passes nlinkrl's own check (its keys exist);
  - two processes share one study at once: both finish, the journal holds the sum of their
    trials, each number once, each with its own run directories;
  - a re-run adds its trials to the study; SIGTERM (Slurm's time limit) fails the running
    trial and queues its parameters, which the next run evaluates; a SIGKILLed process's
    trial is found stale by the next run on this host, failed and evaluated again;
  - `best` prints a fragment that nlinkrl accepts as a config and that holds the best values.
Exit 0 pass, 1 fail, 77 skipped (python3-optuna missing)."""
import argparse
import csv
import io
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TUNE = ROOT / "tools" / "tune.py"
SPACE = """\
[space.ppo]
learning_rate = { float = [3e-4, 3e-3], log = true }
n_epochs = { int = [2, 4] }
hidden = { choices = [16, 32] }
[space.run]
copies = { choices = [1, 2] }
[fixed.eval]
reeval_sets = 2
"""
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def tune(*args, **kw):
    return subprocess.run([sys.executable, str(TUNE), *map(str, args)], capture_output=True, text=True, **kw)


def start(*args):
    return subprocess.Popen([sys.executable, str(TUNE), *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def trials_csv(out):
    r = tune("trials", out)
    assert r.returncode == 0, r.stderr
    return list(csv.DictReader(io.StringIO(r.stdout)))


def wait_for(pred, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.1)
    return False


def children(pid):
    """The processes a pid started, from any of its threads (tune.py starts trainings from a pool)."""
    kids = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            kids += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return kids


def test_score():
    sys.path.insert(0, str(ROOT / "tools"))
    import tune as T
    rng = random.Random(1)
    bad = 0
    for _ in range(20000):
        n = rng.choice([1, 2, 5, 10, 100])
        sets = rng.choice([0, 1, 3, 10])

        def case():
            runs = []
            for _ in range(n):
                ok = rng.random() < 0.5
                runs.append({"success": ok, "fresh_passed": rng.randint(0, sets), "fresh_sets": sets,
                             "timesteps": rng.choice([1, 1280, 2048, 350000, 10**7, rng.randint(1, 10**8)])})
            s, p = T.score(runs)
            return s, (p["successes"], p["fresh_passed"], -p["median_timesteps"])
        (a, ka), (b, kb) = case(), case()
        if (ka > kb) != (a > b) or (ka == kb) != (a == b):
            bad += 1
    check(bad == 0, f"score orders 20000 random pairs lexicographically ({bad} wrong)")
    check(T.parse_seeds("0-4,10,20-22") == [0, 1, 2, 3, 4, 10, 20, 21, 22] and T.seeds_text([0, 1, 2, 5]) == "0-2,5",
          "seed ranges parse and print")
    values = {"ppo.learning_rate": 1e-05, "ppo.hidden": 64, "ppo.normalize_advantage": True, "ppo.backend": "eigen",
              "ppo.gamma": 0.1 + 0.2}
    back = tomllib.loads(T.config_toml(values, "# header\n"))
    check(back["ppo"] == {k.split(".")[1]: v for k, v in values.items()}, "config TOML reads back bit-exactly")


def one_line_error(r, what, needle):
    lines = r.stderr.strip().splitlines()
    check(r.returncode == 2 and len(lines) == 1 and lines[0].startswith("tune: error:") and needle in lines[0],
          f"{what}: exit {r.returncode}, stderr {lines!r}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--nlinkrl", default=str(ROOT / "build" / "nlinkrl"))
    args = ap.parse_args()
    try:
        import optuna
        warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)  # JournalStorage
    except ImportError:
        print("python_tune: skipped (python3-optuna missing: tools/setup.sh)")
        return 77
    nl = os.path.realpath(args.nlinkrl)
    t0 = time.monotonic()
    test_score()
    with tempfile.TemporaryDirectory(prefix="nlinkrl-tune-test.") as tmp:
        tmp = Path(tmp)
        space = tmp / "space.toml"
        space.write_text(SPACE)
        out = tmp / "study"
        base = ["--links", 1, "--seeds", "0-1", "--max-steps", 5120, "--space", space, "--nlinkrl", nl]

        # Bad input: one line, exit 2, nothing written.
        one_line_error(tune("run", out, *base[:-1], tmp / "missing", "--trials", 1), "missing binary", "not found")
        one_line_error(tune("run", out, "--links", 1, "--seeds", "3-1", "--trials", 1, "--nlinkrl", nl),
                       "bad seed range", "3-1")
        (tmp / "typo.toml").write_text("[space.ppo]\nlerning_rate = { float = [1e-4, 1e-3], log = true }\n")
        one_line_error(tune("run", out, *base[:6], "--space", tmp / "typo.toml", "--nlinkrl", nl, "--trials", 1),
                       "unknown key", "unknown key [ppo] lerning_rate")
        one_line_error(tune("run", out, *base[:6], "--space", tmp, "--nlinkrl", nl, "--trials", 1),
                       "unreadable space file", "cannot read the space file")
        one_line_error(tune("best", out), "best of a missing study", "no readable journal")
        check(not out.exists(), "refused runs wrote nothing")

        # The shipped space: every key and bound accepted by this nlinkrl (no training: --trials 0).
        r = tune("run", tmp / "shipped", "--links", 3, "--seeds", "0-4", "--trials", 0, "--nlinkrl", nl)
        check(r.returncode == 0, f"tools/tune_space.toml passes nlinkrl's check ({r.stderr.strip()})")

        # Two processes on one study at once.
        t1 = time.monotonic()
        procs = [start("run", out, *base, "--trials", 2) for _ in range(2)]
        results = [p.communicate(timeout=600) + (p.returncode,) for p in procs]
        for i, (so, se, rc) in enumerate(results):
            check(rc == 0 and so.count("score") == 2, f"concurrent process {i + 1} finished its 2 trials (rc {rc}) {se.strip()}")
        rows = trials_csv(out)
        numbers = sorted(int(r["number"]) for r in rows)
        check(numbers == [0, 1, 2, 3] and all(r["state"] == "COMPLETE" for r in rows),
              f"the journal holds 2 + 2 complete trials, numbers 0-3 once each: {[(r['number'], r['state']) for r in rows]}")
        dirs = sorted(p.name for p in out.glob("trial-*"))
        check(dirs == [f"trial-{i:05d}" for i in range(4)] and all((out / d / "seed-1" / "summary.json").is_file() for d in dirs),
              f"one trial directory per trial with both seeds' runs: {dirs}")
        study = optuna.load_study(study_name="tune", storage=optuna.storages.JournalStorage(
            optuna.storages.JournalFileStorage(str(out / "journal.log"))))
        ok = True
        for t in study.trials:
            cfg = tomllib.loads((Path(t.user_attrs["dir"]) / "trial.toml").read_text())
            flat = {f"{s}.{k}": v for s, tab in cfg.items() for k, v in tab.items()}
            runs = t.user_attrs["runs"]
            ok &= all(flat[k] == v for k, v in t.params.items()) and flat["eval.reeval_sets"] == 2
            ok &= [r["seed"] for r in runs] == [0, 1] and all(r["fresh_sets"] == 2 and r["timesteps"] >= 5120 for r in runs)
            ok &= t.user_attrs["seeds"] == [0, 1] and "score_parts" in t.user_attrs
        check(ok, "each trial records its config, seeds, per-seed success/timesteps/fresh sets and run dirs")
        check(len({tuple(sorted(t.params.items())) for t in study.trials}) == 4, "the two processes sampled 4 different configs")
        print(f"     (two processes: {time.monotonic() - t1:.1f} s)")

        # A run that would not compare with the study is refused.
        one_line_error(tune("run", out, "--links", 1, "--seeds", "0-2", "--max-steps", 5120, "--space", space,
                            "--nlinkrl", nl, "--trials", 1), "other seeds on the same study", "seeds 0-1")

        # A study whose settings are half written (a process that started at the same time is
        # still writing them; seen once in the Slurm test): the missing ones are written, the
        # run goes on, and the settings it wrote are its own.
        half = tmp / "half"
        half.mkdir()
        storage = optuna.storages.JournalStorage(optuna.storages.JournalFileStorage(str(half / "journal.log")))
        optuna.create_study(study_name="tune", storage=storage, direction="maximize").set_user_attr("links", 1)
        r = tune("run", half, *base, "--trials", 0)
        attrs = optuna.load_study(study_name="tune", storage=optuna.storages.JournalStorage(
            optuna.storages.JournalFileStorage(str(half / "journal.log")))).user_attrs
        check(r.returncode == 0 and attrs.get("seeds") == [0, 1] and attrs.get("max_steps") == 5120 and "fixed" in attrs,
              f"a half-recorded study gets the missing settings and the run goes on (rc {r.returncode}) {r.stderr.strip()}")

        # Re-running continues the study.
        r = tune("run", out, *base, "--trials", 1)
        check(r.returncode == 0 and "holds 5 (5 complete)" in r.stdout, f"a re-run adds 1 trial: {r.stdout.strip()[-80:]} {r.stderr.strip()}")

        # The signal cases need a training that is still running when the signal comes: a
        # wrapper holds `train` for up to 60 s while the flag file exists (SIGTERM ends it).
        flag, wrapper = tmp / "slow", tmp / "nlinkrl-slow"
        wrapper.write_text(f"""#!/bin/sh
case " $* " in *" --max-steps -1 "*) ;; *" train "*)  # not tune.py's dry check: a training
  if [ -e '{flag}' ]; then
    trap 'kill $s; exit 143' TERM
    sleep 60 & s=$!
    wait $s
  fi;;
esac
exec '{nl}' "$@"
""")
        wrapper.chmod(0o755)
        slow = base[:-1] + [wrapper]

        # SIGTERM (Slurm's time limit): the running trial fails, its parameters are queued,
        # the next run takes them.
        flag.touch()
        p = start("run", out, *slow, "--trials", 1)
        check(wait_for(lambda: (out / "trial-00005" / "seed-0.log").exists() and children(p.pid), 60),
              "trial 5 started")
        p.send_signal(signal.SIGTERM)
        _, se = p.communicate(timeout=60)
        rows = trials_csv(out)
        check(p.returncode == 130 and [r["state"] for r in rows[5:]] == ["FAIL", "WAITING"],
              f"SIGTERM: exit {p.returncode}, trial 5 failed and its parameters queued: {[r['state'] for r in rows[5:]]}")
        flag.unlink()
        r = tune("run", out, *base, "--trials", 1)
        rows = trials_csv(out)
        params = lambda row: {k: v for k, v in row.items() if k.startswith(("ppo.", "run."))}
        check(r.returncode == 0 and len(rows) == 7 and rows[6]["state"] == "COMPLETE" and params(rows[5]) == params(rows[6]),
              "the next run evaluated the queued parameters as trial 6")

        # SIGKILL: tune.py writes nothing; the next run on this host finds trial 7 stale.
        flag.touch()
        p = start("run", out, *slow, "--trials", 1)
        check(wait_for(lambda: (out / "trial-00007" / "seed-0.log").exists() and children(p.pid), 60),
              "trial 7 started")
        kids = children(p.pid)
        p.kill()
        p.communicate()
        for k in kids:  # the orphaned wrapper: tune.py could not stop it
            try:
                os.kill(k, signal.SIGTERM)
            except ProcessLookupError:
                pass
        flag.unlink()
        r = tune("run", out, *base, "--trials", 1)
        rows = trials_csv(out)
        check(r.returncode == 0 and "trial 7 of pid" in r.stdout and [x["state"] for x in rows[7:]] == ["FAIL", "COMPLETE"]
              and "stale" in rows[7]["error"] and params(rows[7]) == params(rows[8]),
              f"a killed process's trial is failed and re-evaluated: {[x['state'] for x in rows[7:]]}")

        # best: a config fragment nlinkrl accepts, holding the best trial's values.
        r = tune("best", out, "--out", tmp / "best.toml")
        frag = tomllib.loads((tmp / "best.toml").read_text())
        best = max((x for x in rows if x["state"] == "COMPLETE"), key=lambda x: float(x["score"]))
        check(r.returncode == 0 and frag["ppo"]["n_epochs"] == int(best["ppo.n_epochs"]) and frag["eval"]["reeval_sets"] == 2,
              "best writes the best trial's values and the fixed ones")
        d = subprocess.run([nl, "train", "--config", str(tmp / "best.toml"), "--links", "1", "--max-steps", "-1",
                            "--out", str(tmp / "x"), "--quiet"], capture_output=True, text=True)
        check(d.returncode == 2 and "max_steps (-1)" in d.stderr, f"nlinkrl accepts the best fragment as a config ({d.stderr.strip()})")
        # --enqueue: a known config runs first (once per study); one outside the space is refused.
        enq, start_cfg = tmp / "enq", tmp / "start.toml"
        start_cfg.write_text("[ppo]\nn_epochs = 3\nhidden = 16\n")
        (tmp / "outside.toml").write_text("[ppo]\nhidden = 64\n")
        one_line_error(tune("run", enq, *base, "--trials", 1, "--enqueue", tmp / "outside.toml"),
                       "an enqueued value outside the space", "ppo.hidden = 64 is outside its range")
        for _ in range(2):
            r = tune("run", enq, *base, "--trials", 1, "--startup-trials", 0, "--enqueue", start_cfg)
            check(r.returncode == 0, f"a run with --enqueue and --startup-trials 0 completes ({r.stderr.strip()})")
        study = optuna.load_study(study_name="tune", storage=optuna.storages.JournalStorage(
            optuna.storages.JournalFileStorage(str(enq / "journal.log"))))
        first, second = study.trials[0], study.trials[1]
        check(first.params["ppo.n_epochs"] == 3 and first.params["ppo.hidden"] == 16
              and "enqueued_from" in first.user_attrs and "enqueued_from" not in second.user_attrs,
              f"the enqueued config is trial 0 and is not queued again: {first.params} / {second.user_attrs.keys()}")
    print(f"python_tune: {'FAILED: ' + '; '.join(failures) if failures else 'passed'} ({time.monotonic() - t0:.1f} s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
