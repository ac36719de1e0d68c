#!/usr/bin/python3
"""Cross-check an nlinkrl policy file from Python: torch.jit.load it, read meta.json, and
compare its forces with `nlinkrl eval --dump-actions` on the same states (within 1e-6 of the
force range f_cart: both sides compute in float32, in different summation orders, so they
differ by a few float32 ulps of the output).

usage: tools/check_torchscript.py POLICY.pt [--nlinkrl build/nlinkrl] [--tol 1e-6]
Runs under Debian's /usr/bin/python3 (python3-torch, python3-numpy)."""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile

import torch


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("policy")
    ap.add_argument("--nlinkrl", default=os.path.join(os.path.dirname(__file__), "..", "build", "nlinkrl"))
    ap.add_argument("--tol", type=float, default=1e-6, help="tolerance as a fraction of f_cart")
    args = ap.parse_args()

    extra = {"meta.json": ""}
    module = torch.jit.load(args.policy, _extra_files=extra)
    meta = json.loads(extra["meta.json"])
    if meta.get("format") != "nlinkrl-policy":
        print(f"check_torchscript: {args.policy}: meta.json is not an nlinkrl policy's", file=sys.stderr)
        return 1
    links = int(meta["links"])

    with tempfile.TemporaryDirectory() as tmp:
        dump = os.path.join(tmp, "actions.csv")
        subprocess.run([args.nlinkrl, "eval", args.policy, "--tests", "1", "--n-eval", "4",
                        "--dump-actions", dump], check=True, stdout=subprocess.DEVNULL)
        with open(dump, newline="") as f:
            rows = list(csv.reader(f))
    header, rows = rows[0], rows[1:]
    if len(header) != 2 * links + 3:
        print(f"check_torchscript: dump has {len(header)} columns, expected {2 * links + 3}", file=sys.stderr)
        return 1
    states = torch.tensor([[float(v) for v in r[:-1]] for r in rows], dtype=torch.float64)
    ours = torch.tensor([float(r[-1]) for r in rows], dtype=torch.float64)
    with torch.no_grad():
        theirs = module(states).to(torch.float64)
    if tuple(theirs.shape) != (len(rows), 1):
        print(f"check_torchscript: forward returned shape {tuple(theirs.shape)}", file=sys.stderr)
        return 1
    worst = (theirs[:, 0] - ours).abs().max().item()
    f_max = float(meta["task"]["force_max"])
    inside = bool((theirs.abs() <= f_max + 1e-6).all())
    print(f"{args.policy}: {meta['kind']} {meta['action']} {links}-link, {len(rows)} states, "
          f"max |python - nlinkrl| = {worst:.3g} N (tolerance {args.tol * f_max:.3g} N), "
          f"within +-{f_max:g} N: {inside}")
    return 0 if worst <= args.tol * f_max and inside else 1


if __name__ == "__main__":
    sys.exit(main())
