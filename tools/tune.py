#!/usr/bin/python3
"""Tunes `nlinkrl train` with Optuna (ask and tell) on a study that several processes share.

  tools/tune.py run OUT --links 3 --seeds 0-4 --trials 20 [--jobs 2] [--max-steps B]
                        [--space tools/tune_space.toml] [--study tune] [--nlinkrl build/nlinkrl]
  tools/tune.py best OUT [--out presets/robust.toml]     the best trial as a config TOML
  tools/tune.py trials OUT                               every trial as CSV

`run` adds --trials trials to the study in OUT/journal.log (Optuna JournalFileStorage: any
number of processes, or Slurm array tasks, on one shared filesystem join the same study; the
same command again adds --trials more). Each trial samples the space file (section.key ->
distribution), writes OUT/trial-NNNNN/trial.toml and trains it on every seed
(`nlinkrl train --config trial.toml --seed S --links N --out OUT/trial-NNNNN/seed-S --quiet`,
--jobs at once). Its score, maximised, is lexicographic: successes, then fresh test sets
passed, then fewer timesteps (see score()). docs/robust.md, "Tuning it"; the full reference: docs/history/robust-rounds.md, "Tuning".
Runs under Debian's /usr/bin/python3 with python3-optuna (tools/setup.sh)."""
import argparse
import concurrent.futures
import csv
import json
import os
import re
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SPACE = ROOT / "tools" / "tune_space.toml"
DEFAULT_NLINKRL = ROOT / "build" / "nlinkrl"
JOURNAL = "journal.log"
# Scale of the timesteps term: any positive value keeps the order; 1e6 keeps v well inside
# (0, 1) for budgets up to ~1e7, so two medians a rollout apart still differ in a double.
T_REF = 1e6
# What a study was made with (study user attrs): its scores compare only under these.
STUDY_KEYS = ("links", "seeds", "max_steps", "fixed")


class TuneError(Exception):
    """Bad input or a refused state: printed as one line, exit code 2."""


class Interrupted(Exception):
    pass


def import_optuna():
    try:
        import optuna
    except ImportError:
        raise TuneError("python3-optuna is missing: run tools/setup.sh (apt-get install python3-optuna)")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    # constant_liar is marked experimental in Optuna 3.1; it is what keeps parallel workers apart.
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


# ---------------------------------------------------------------- input

def parse_seeds(text):
    """'0-4,10,20-22' -> [0, 1, 2, 3, 4, 10, 20, 21, 22]; refuses empty, reversed, repeated."""
    seeds = []
    for part in text.split(","):
        m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not m:
            raise TuneError(f"bad seed range '{text}': expected e.g. 0-4 or 0-4,10,20-22 (whole numbers)")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if hi < lo:
            raise TuneError(f"bad seed range '{part.strip()}': the end is below the start")
        if hi >= 2**64:
            raise TuneError(f"bad seed range '{part.strip()}': seeds are below 2^64")
        if hi - lo >= 100000:
            raise TuneError(f"bad seed range '{part.strip()}': more than 100000 seeds")
        seeds.extend(range(lo, hi + 1))
    if len(set(seeds)) != len(seeds):
        raise TuneError(f"bad seed range '{text}': a seed is given twice")
    return seeds


def seeds_text(seeds):
    """The inverse of parse_seeds, for messages and the best fragment."""
    parts, i = [], 0
    while i < len(seeds):
        j = i
        while j + 1 < len(seeds) and seeds[j + 1] == seeds[j] + 1:
            j += 1
        parts.append(str(seeds[i]) if i == j else f"{seeds[i]}-{seeds[j]}")
        i = j + 1
    return ",".join(parts)


# Given by tune.py's own options: a space or fixed value for them would be overridden silently.
RESERVED = {"model.links": "--links", "run.seed": "--seeds"}


def read_toml(path, what):
    """A TOML file as a dict; TuneError naming `what` (e.g. 'the space file') if it cannot be read."""
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as e:
        raise TuneError(f"cannot read {what} {path}: {e.strerror}")
    except tomllib.TOMLDecodeError as e:
        raise TuneError(f"{what} {path}: {e}")


def load_space(path, optuna, max_steps):
    """The space file -> ({name: distribution}, {name: fixed value}), names 'section.key'."""
    doc = read_toml(path, "the space file")
    extra = set(doc) - {"space", "fixed"}
    if extra:
        raise TuneError(f"{path}: unknown table [{sorted(extra)[0]}] (expected [space.<section>] and [fixed.<section>])")
    D = optuna.distributions
    space, fixed = {}, {}
    for part in ("space", "fixed"):
        for section, table in doc.get(part, {}).items():
            if not isinstance(table, dict):
                raise TuneError(f"{path}: [{part}] {section} must be a table [{part}.{section}] of keys")
            for key, spec in table.items():
                name = f"{section}.{key}"
                at = f"{path}: [{part}.{section}] {key}"
                if name in RESERVED:
                    raise TuneError(f"{at}: given by tune.py's {RESERVED[name]}, not by the space file")
                if name == "run.max_steps" and max_steps is not None:
                    raise TuneError(f"{at}: conflicts with --max-steps (give one of them)")
                if name in space or name in fixed:
                    raise TuneError(f"{at}: given twice")
                if part == "fixed":
                    if isinstance(spec, (dict, list)):
                        raise TuneError(f"{at}: a fixed value must be a number, boolean or string")
                    fixed[name] = spec
                    continue
                space[name] = distribution(spec, at, D)
    if not space:
        raise TuneError(f"{path}: no [space.<section>] key to tune")
    return space, fixed


def enqueued_params(path, space):
    """--enqueue: a known config (a TOML fragment, e.g. a preset) to run as the next trial, once
    per study (skip_if_exists): its values for the space's keys, each inside its distribution."""
    doc = read_toml(path, "--enqueue")
    params = {}
    for section, table in doc.items():
        if not isinstance(table, dict):
            raise TuneError(f"--enqueue {path}: '{section}' must be a table of keys")
        for key, value in table.items():
            name = f"{section}.{key}"
            if name not in space:
                raise TuneError(f"--enqueue {path}: {name} is not a key of the search space")
            try:
                inside = space[name]._contains(space[name].to_internal_repr(value))
            except (ValueError, TypeError):  # a categorical's unknown choice
                inside = False
            if not inside:
                raise TuneError(f"--enqueue {path}: {name} = {value!r} is outside its range in the search space")
            params[name] = value
    return params


def distribution(spec, at, D):
    """{ float = [lo, hi], log?, step? } | { int = [lo, hi], log?, step? } | { choices = [...] }"""
    if not isinstance(spec, dict):
        raise TuneError(f"{at}: expected {{ float = [lo, hi] }}, {{ int = [lo, hi] }} or {{ choices = [...] }}")
    kinds = [k for k in ("float", "int", "choices") if k in spec]
    if len(kinds) != 1:
        raise TuneError(f"{at}: give exactly one of float, int, choices")
    kind = kinds[0]
    extra = set(spec) - {kind, "log", "step"}
    if extra or (kind == "choices" and ({"log", "step"} & set(spec))):
        bad = sorted(extra or ({"log", "step"} & set(spec)))[0]
        raise TuneError(f"{at}: unknown option '{bad}' for {kind}")
    value = spec[kind]
    try:
        if kind == "choices":
            if not isinstance(value, list) or not value or any(isinstance(v, (dict, list)) for v in value):
                raise TuneError(f"{at}: choices must be a non-empty list of numbers, booleans or strings")
            if len(set(map(repr, value))) != len(value):
                raise TuneError(f"{at}: a choice is listed twice")
            return D.CategoricalDistribution(value)
        if not isinstance(value, list) or len(value) != 2:
            raise TuneError(f"{at}: {kind} must be [low, high]")
        log = spec.get("log", False)
        if not isinstance(log, bool):
            raise TuneError(f"{at}: log must be true or false")
        if kind == "int":
            if not all(isinstance(v, int) and not isinstance(v, bool) for v in value + [spec.get("step", 1)]):
                raise TuneError(f"{at}: int bounds and step must be integers")
            return D.IntDistribution(value[0], value[1], log=log, step=spec.get("step", 1))
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            raise TuneError(f"{at}: float bounds must be numbers")
        return D.FloatDistribution(float(value[0]), float(value[1]), log=log, step=spec.get("step"))
    except ValueError as e:  # Optuna's own checks: low > high, log with 0, step with log, ...
        raise TuneError(f"{at}: {e}")


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # the shortest text that reads back as the same double (valid TOML)
    return json.dumps(v)  # a TOML basic string (same escapes)


def config_toml(values, header=""):
    """{'ppo.gamma': 0.99, ...} -> TOML text with one table per section, sorted."""
    sections = {}
    for name, v in values.items():
        section, key = name.split(".", 1)
        sections.setdefault(section, {})[key] = v
    out = [header.rstrip("\n")] if header else []
    for section in sorted(sections):
        out.append(f"[{section}]")
        out += [f"{k} = {toml_value(v)}" for k, v in sorted(sections[section].items())]
        out.append("")
    return "\n".join(out)


def atomic_write(path, text):
    """Temporary name in the same folder, fsync, rename: readers see the old or the new file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def check_binary(path):
    p = Path(path)
    if not p.is_file() or not os.access(p, os.X_OK):
        raise TuneError(f"nlinkrl binary '{path}' not found or not executable (build it with tools/build.sh, or give --nlinkrl PATH)")
    return str(p.resolve())


def dry_check(nlinkrl, links, space, fixed):
    """Lets nlinkrl itself judge the space before any training: configs with every key at its
    low and high end (and every categorical choice) are loaded with --max-steps -1, which
    nlinkrl refuses only after the file's keys and ranges passed (no run directory is made).
    This leans on the budget check coming last: were nlinkrl ever to refuse -1 while parsing
    its flags, every space would be refused here, and the ctest python_tune says so."""
    n = max([2] + [len(d.choices) for d in space.values() if hasattr(d, "choices")])
    configs = []
    for i in range(n):
        values = dict(fixed)
        for name, d in space.items():
            if hasattr(d, "choices"):
                values[name] = d.choices[i % len(d.choices)]
            else:
                values[name] = d.low if i % 2 == 0 else d.high
        configs.append(values)
    what = [f"the ranges' {'low' if i % 2 == 0 else 'high'} ends and choice {i + 1} (cycling) of each list" for i in range(n)]
    with tempfile.TemporaryDirectory(prefix="nlinkrl-tune-check.") as tmp:
        def one(i):
            cfg = Path(tmp) / f"check{i}.toml"
            cfg.write_text(config_toml(configs[i]))
            r = subprocess.run([nlinkrl, "train", "--config", str(cfg), "--links", str(links), "--max-steps", "-1",
                                "--out", str(Path(tmp) / f"run{i}"), "--quiet"], capture_output=True, text=True)
            return r, cfg
        with concurrent.futures.ThreadPoolExecutor(n) as pool:  # brief (loading LibTorch, ~1 s): all at once
            for i, (r, cfg) in enumerate(pool.map(one, range(n))):
                msg = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit code {r.returncode}"
                if r.returncode == 2 and "max_steps (-1)" in msg:
                    continue  # the budget check comes last: everything else in the file is valid
                msg = msg.removeprefix("nlinkrl: error: ").replace(str(cfg) + ": ", "")
                raise TuneError(f"the space is refused by nlinkrl ({nlinkrl}), with {what[i]}: {msg}")


# ---------------------------------------------------------------- score

def score(runs):
    """Successes first, fresh sets next, timesteps last, as one number to maximise:

        score = (s + (f + v) / (m + 1)) / n,   v = 1 / (1 + T / 1e6)

    n seeds, s of them succeeded; m fresh (reeval) test sets were run over all n final
    policies and f of them passed; T is the median of the seeds' timesteps (a failed training
    counts the timesteps it spent, i.e. its budget). v lies in (0, 1) and falls as T grows, so
    (f + v) / (m + 1) lies in (0, 1): it can never reach one more success (s / n is the
    integer part of n * score), and v can never reach one more fresh set. Hence the order is
    strictly lexicographic for any n, m and T > 0."""
    n = len(runs)
    s = sum(r["success"] for r in runs)
    f = sum(r["fresh_passed"] for r in runs)
    m = sum(r["fresh_sets"] for r in runs)
    t = statistics.median(r["timesteps"] for r in runs)
    v = 1.0 / (1.0 + t / T_REF)
    return (s + (f + v) / (m + 1)) / n, {"successes": s, "seeds": n, "fresh_passed": f, "fresh_sets": m,
                                          "success_rate": s / n, "fresh_pass_rate": f / m if m else 0.0,
                                          "median_timesteps": t}


def read_run(run_dir, seed):
    with open(Path(run_dir) / "summary.json") as f:
        s = json.load(f)
    fresh = s.get("reeval", [])
    return {"seed": seed, "dir": str(run_dir), "success": bool(s["success"]), "timesteps": int(s["timesteps"]),
            "fresh_passed": sum(bool(x.get("pass")) for x in fresh), "fresh_sets": len(fresh),
            "wall_s": round(float(s.get("wall_s", 0.0)), 3)}


# ---------------------------------------------------------------- study

def open_study(optuna, journal, name, sampler=None, create=True):
    try:
        storage = optuna.storages.JournalStorage(optuna.storages.JournalFileStorage(str(journal)))
    except OSError as e:
        raise TuneError(f"cannot open the journal {journal}: {e.strerror}")
    if create:
        return optuna.create_study(study_name=name, storage=storage, sampler=sampler, direction="maximize",
                                   load_if_exists=True)
    names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    if name is None:
        if len(names) != 1:
            raise TuneError(f"{journal} holds {len(names)} studies ({', '.join(names) or 'none'}): give --study")
        name = names[0]
    if name not in names:
        raise TuneError(f"{journal} has no study '{name}' (it has: {', '.join(names) or 'none'})")
    return optuna.load_study(study_name=name, storage=storage, sampler=sampler)


def check_settings(study, journal, settings):
    """A study's scores compare only under one set of seeds, links, budget and fixed values:
    the first process records them, later ones must give the same."""
    have = study.user_attrs
    # Every key still missing, not only when all are: a process started at the same time may be
    # half-way through writing them (seen in the Slurm test: links written, fixed not yet).
    missing = [k for k in STUDY_KEYS if k not in have]
    if missing:
        for k in missing:
            study.set_user_attr(k, settings[k])
        have = study.user_attrs  # re-read: a process started at the same time may have won
    for k in STUDY_KEYS:
        if have.get(k) != settings[k]:
            shown = {k2: (seeds_text(have.get(k2) or []) if k2 == "seeds" else have.get(k2)) for k2 in STUDY_KEYS}
            mine = seeds_text(settings[k]) if k == "seeds" else settings[k]
            raise TuneError(f"study '{study.study_name}' in {journal} was made with "
                            + ", ".join(f"{k2} {shown[k2]}" for k2 in STUDY_KEYS)
                            + f"; this run gives {k} {mine} (scores would not compare: use another --study)")


def pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def fail_stale(optuna, study):
    """A trial left RUNNING by a process of this host that no longer exists (killed, node
    reboot) is failed and its parameters queued again, so a re-run evaluates them. Trials of
    other hosts cannot be judged from here and stay as they are."""
    host = socket.gethostname()
    TS = optuna.trial.TrialState
    for t in study.get_trials(deepcopy=False, states=(TS.RUNNING,)):
        a = t.user_attrs
        if a.get("host") == host and isinstance(a.get("pid"), int) and not pid_alive(a["pid"]):
            try:
                study._storage.set_trial_user_attr(t._trial_id, "error", "stale: its process ended without a result")
                study.tell(t.number, state=TS.FAIL)
            except RuntimeError:  # another process of this host failed it first: it queues it again
                continue
            study.enqueue_trial(t.params, user_attrs={"requeued_from": t.number})
            print(f"tune: trial {t.number} of pid {a['pid']} was left running; failed, its parameters queued again",
                  flush=True)


# ---------------------------------------------------------------- run

class Trial:
    def __init__(self, trial, out, seeds):
        self.trial = trial
        self.number = trial.number
        self.dir = out / f"trial-{trial.number:05d}"
        self.todo = list(seeds)
        self.running = 0
        self.runs = {}
        self.error = None
        self.start = time.monotonic()


def cmd_run(args):
    optuna = import_optuna()
    seeds = parse_seeds(args.seeds)
    nlinkrl = check_binary(args.nlinkrl)
    if args.links < 1:
        raise TuneError(f"--links must be >= 1, got {args.links}")
    if args.trials < 0 or args.jobs < 1 or args.startup_trials < 0:
        raise TuneError("--trials and --startup-trials must be >= 0 and --jobs >= 1")
    if args.max_steps is not None and args.max_steps < 1:
        raise TuneError(f"--max-steps must be >= 1, got {args.max_steps}")
    space, fixed = load_space(args.space, optuna, args.max_steps)
    start_params = enqueued_params(args.enqueue, space) if args.enqueue else None
    dry_check(nlinkrl, args.links, space, fixed)  # before anything is written
    out = Path(args.out).absolute()  # trials record their run dirs: valid from any working directory
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise TuneError(f"cannot make {out}: {e.strerror}")
    journal = Path(args.journal) if args.journal else out / JOURNAL

    sampler = optuna.samplers.TPESampler(seed=args.sampler_seed, constant_liar=True,
                                         n_startup_trials=args.startup_trials)
    study = open_study(optuna, journal, args.study, sampler)
    check_settings(study, journal, {"links": args.links, "seeds": seeds, "max_steps": args.max_steps, "fixed": fixed})
    fail_stale(optuna, study)
    if start_params is not None:
        study.enqueue_trial(start_params, user_attrs={"enqueued_from": str(args.enqueue)}, skip_if_exists=True)

    def on_term(signum, frame):
        raise Interrupted()
    signal.signal(signal.SIGTERM, on_term)  # Slurm's time limit: finish the journal cleanly

    procs, stopping = set(), threading.Event()

    def train(t, seed):
        run_dir = t.dir / f"seed-{seed}"
        cmd = [nlinkrl, "train", "--config", str(t.dir / "trial.toml"), "--seed", str(seed),
               "--links", str(args.links), "--out", str(run_dir), "--quiet"]
        if args.max_steps is not None:
            cmd += ["--max-steps", str(args.max_steps)]
        with open(t.dir / f"seed-{seed}.log", "w") as log:
            if stopping.is_set():
                return f"seed {seed}: interrupted"
            p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
            procs.add(p)
            if stopping.is_set():  # the interrupt came between the check and Popen
                p.terminate()
            try:
                rc = p.wait()
            finally:
                procs.discard(p)
        if rc != 0:
            text = (t.dir / f"seed-{seed}.log").read_text().strip().splitlines()
            return f"seed {seed}: " + (text[-1] if text else f"exit code {rc}")
        run = read_run(run_dir, seed)
        if not args.keep_checkpoints:
            shutil.rmtree(run_dir / "checkpoints", ignore_errors=True)
        return run

    def new_trial():
        trial = study.ask(space)
        t = Trial(trial, out, seeds)
        for k, v in (("host", socket.gethostname()), ("pid", os.getpid()), ("seeds", seeds),
                     ("nlinkrl", nlinkrl), ("dir", str(t.dir))):
            trial.set_user_attr(k, v)
        try:
            t.dir.mkdir()  # exclusive: trial numbers are unique within a journal
        except FileExistsError:
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
            raise TuneError(f"{t.dir} exists but trial {t.number} is new: {journal} is not the journal these "
                            "trials were made with (use a fresh OUT or the old journal)")
        atomic_write(t.dir / "trial.toml", config_toml({**fixed, **trial.params},
                                                       f"# nlinkrl tune: study '{study.study_name}', trial {t.number}\n"))
        return t

    def finish(t):
        t.trial.set_user_attr("runs", [t.runs[s] for s in seeds if s in t.runs])
        t.trial.set_user_attr("wall_s", round(time.monotonic() - t.start, 3))
        if t.error:
            t.trial.set_user_attr("error", t.error)
            study.tell(t.trial, state=optuna.trial.TrialState.FAIL)
            print(f"trial {t.number}: failed: {t.error}", flush=True)
            return False
        value, parts = score([t.runs[s] for s in seeds])
        t.trial.set_user_attr("score_parts", parts)
        study.tell(t.trial, value)
        print(f"trial {t.number}: score {value:.6f} ({parts['successes']}/{parts['seeds']} succeeded, fresh sets "
              f"{parts['fresh_passed']}/{parts['fresh_sets']}, median {parts['median_timesteps']:g} timesteps, "
              f"{time.monotonic() - t.start:.1f} s) {json.dumps(t.trial.params)}", flush=True)
        return True

    active, futures = [], {}
    asked, failures_in_a_row = 0, 0
    pool = concurrent.futures.ThreadPoolExecutor(args.jobs)
    try:
        while True:
            while len(futures) < args.jobs:
                t = next((t for t in active if t.todo and not t.error), None)
                if t is None:
                    if asked == args.trials:
                        break
                    t = new_trial()
                    asked += 1
                    active.append(t)
                seed = t.todo.pop(0)
                t.running += 1
                futures[pool.submit(train, t, seed)] = (t, seed)
            if not futures:
                break
            done, _ = concurrent.futures.wait(futures, return_when=concurrent.futures.FIRST_COMPLETED)
            for fut in done:
                t, seed = futures.pop(fut)
                t.running -= 1
                try:
                    result = fut.result()
                except (OSError, ValueError, KeyError) as e:  # no summary.json, a torn one, ...
                    result = f"seed {seed}: {type(e).__name__}: {e}"
                if isinstance(result, str):
                    t.error = t.error or result  # the first failure names the trial's; no more seeds start
                else:
                    t.runs[seed] = result
                if t.running == 0 and (t.error or not t.todo):
                    active.remove(t)
                    failures_in_a_row = 0 if finish(t) else failures_in_a_row + 1
                    if failures_in_a_row >= args.max_failures:
                        raise TuneError(f"{failures_in_a_row} trials in a row failed, the last: {t.error}")
    except (Interrupted, KeyboardInterrupt):
        print("tune: interrupted; the unfinished trials are failed and queued again", file=sys.stderr, flush=True)
        raise
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second TERM must not cut the journal writes below
        stopping.set()
        for p in list(procs):
            p.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        for t in active:  # unfinished: not RUNNING forever, and evaluated again by a later run
            t.trial.set_user_attr("error", t.error or "interrupted")
            study.tell(t.trial, state=optuna.trial.TrialState.FAIL, skip_if_finished=True)
            study.enqueue_trial(t.trial.params, user_attrs={"requeued_from": t.number})
    complete = len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))
    print(f"tune: {asked} trial(s) added; study '{study.study_name}' holds {len(study.trials)} "
          f"({complete} complete) in {journal}", flush=True)
    return 0


# ---------------------------------------------------------------- best, trials

def study_for_reading(args):
    optuna = import_optuna()
    p = Path(args.study_dir)
    journal = p / JOURNAL if p.is_dir() else p
    if not journal.is_file() or not os.access(journal, os.R_OK):
        raise TuneError(f"no readable journal at {journal}")
    return optuna, open_study(optuna, journal, args.study, create=False), journal


def cmd_best(args):
    optuna, study, journal = study_for_reading(args)
    complete = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    if not complete:
        raise TuneError(f"study '{study.study_name}' in {journal} has no complete trial yet")
    best = study.best_trial
    a, p = study.user_attrs, best.user_attrs.get("score_parts", {})
    budget = a.get("max_steps")
    header = (f"# nlinkrl tune: study '{study.study_name}' ({journal}), best of {len(complete)} complete trials: "
              f"trial {best.number}\n"
              f"# score {best.value:.6f}: {p.get('successes')}/{p.get('seeds')} succeeded, fresh sets "
              f"{p.get('fresh_passed')}/{p.get('fresh_sets')} passed, median {p.get('median_timesteps', 0):g} timesteps\n"
              f"# tuned on {a.get('links')} link(s), seeds {seeds_text(a.get('seeds') or [])}, "
              f"budget {budget if budget is not None else 'the config default'}; the study's fixed values included\n")
    text = config_toml({**(a.get("fixed") or {}), **best.params}, header)
    if args.out:
        atomic_write(args.out, text)
        print(f"tune: trial {best.number} written to {args.out}")
    else:
        sys.stdout.write(text)
    return 0


def cmd_trials(args):
    optuna, study, _ = study_for_reading(args)
    trials = study.get_trials(deepcopy=False)
    names = sorted({k for t in trials for k in t.params})
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(["number", "state", "score", "successes", "seeds", "fresh_passed", "fresh_sets", "median_timesteps",
                "wall_s", "error"] + names)
    for t in trials:
        p = t.user_attrs.get("score_parts", {})
        w.writerow([t.number, t.state.name, "" if t.value is None else f"{t.value:.9g}", p.get("successes", ""),
                    p.get("seeds", ""), p.get("fresh_passed", ""), p.get("fresh_sets", ""),
                    p.get("median_timesteps", ""), t.user_attrs.get("wall_s", ""), t.user_attrs.get("error", "")]
                   + [t.params.get(n, "") for n in names])
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="tune.py", description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[1:]))
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="add trials to the study in OUT (made if missing)")
    r.add_argument("out", metavar="OUT", help="study folder: journal.log and trial-NNNNN/seed-S/ run directories")
    r.add_argument("--links", type=int, required=True, help="number of pendulum links N")
    r.add_argument("--seeds", required=True, help="tuning seeds, e.g. 0-4 or 0-4,10,20-22")
    r.add_argument("--trials", type=int, required=True,
                   help="trials THIS process adds (not a total): a re-run, or each array task, adds as many again")
    r.add_argument("--jobs", type=int, default=1, help="trainings at once, across seeds and trials (default 1)")
    r.add_argument("--max-steps", type=int, help="training budget per seed (default: the config's, n_learn)")
    r.add_argument("--space", default=str(DEFAULT_SPACE), help=f"search space TOML (default {DEFAULT_SPACE.relative_to(ROOT)})")
    r.add_argument("--study", default="tune", help="study name in the journal (default tune)")
    r.add_argument("--journal", help="journal file (default OUT/journal.log); on a filesystem every process sees")
    r.add_argument("--nlinkrl", default=str(DEFAULT_NLINKRL), help="the nlinkrl binary (default build/nlinkrl)")
    r.add_argument("--sampler-seed", type=int, help="TPE sampler seed (default: random; give each process its own)")
    r.add_argument("--max-failures", type=int, default=5, help="stop after this many failed trials in a row (default 5)")
    r.add_argument("--startup-trials", type=int, default=10,
                   help="random trials before TPE models the results (default 10, Optuna's)")
    r.add_argument("--enqueue", metavar="TOML",
                   help="queue this config's values (keys of the space) as the next trial, once per study")
    r.add_argument("--keep-checkpoints", action="store_true", help="keep each training's checkpoints/ (default: removed)")
    for name, helptext in (("best", "print the best trial's values as a config TOML (presets/robust.toml)"),
                           ("trials", "print every trial as CSV: state, score and its parts, parameters")):
        b = sub.add_parser(name, help=helptext)
        b.add_argument("study_dir", metavar="OUT", help="study folder (or its journal file)")
        b.add_argument("--study", help="study name (default: the journal's only study)")
        if name == "best":
            b.add_argument("--out", help="write the fragment here (atomically) instead of stdout")
    args = ap.parse_args(argv)
    try:
        return {"run": cmd_run, "best": cmd_best, "trials": cmd_trials}[args.command](args)
    except TuneError as e:
        print(f"tune: error: {e}", file=sys.stderr)
        return 2
    except (Interrupted, KeyboardInterrupt):
        return 130


if __name__ == "__main__":
    sys.exit(main())
