#!/usr/bin/env python3
"""Fails (exit 1) when an include runs back up nlinkrl's layer order (docs/architecture.md).

Each part of include/nlinkrl/<part>/ and src/<part>/ may include only its own part and the
parts to its left in LAYERS; cli and python are the two front ends on top. LibTorch's headers
are included only in the part "torch" (the plugin libnlinkrl_torch.so, opened on first use),
and no front end includes that part: the executable and the Python module do not link LibTorch. Run by ctest
(`layers`); `tools/check_layers.py --graph` prints the part-to-part include edges.
"""
import argparse
import pathlib
import re
import sys

LAYERS = ["util", "env", "curriculum", "eval", "io", "rl", "config", "train", "sweep", "torch", "cli"]
TOP = {"python": len(LAYERS)}  # beside cli: the bindings may include any layer, none includes them
INCLUDE = re.compile(r'^\s*#\s*include\s*"nlinkrl/([A-Za-z0-9_]+)/([^"]+)"')
TORCH_HEADER = re.compile(r'^\s*#\s*include\s*<(torch|ATen|c10|caffe2)/')
TORCH_PART = "torch"
FRONT_ENDS = {"cli", "python"}


def rank(part):
    if part in TOP:
        return TOP[part]
    return LAYERS.index(part) if part in LAYERS else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=str(pathlib.Path(__file__).resolve().parent.parent),
                    help="repository root (default: this script's repository)")
    ap.add_argument("--graph", action="store_true", help="print the part-to-part edges")
    args = ap.parse_args()
    root = pathlib.Path(args.root)
    problems, edges = [], {}
    for base in (root / "include" / "nlinkrl", root / "src"):
        for path in sorted(base.rglob("*")):
            if path.suffix not in (".hpp", ".cpp", ".h", ".cc") or not path.is_file():
                continue
            part = path.relative_to(base).parts[0]
            if len(path.relative_to(base).parts) < 2:
                continue
            here = rank(part)
            if here is None:
                problems.append(f"{path.relative_to(root)}: part '{part}' is not in the layer list")
                continue
            for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                if part != TORCH_PART and TORCH_HEADER.match(line):
                    problems.append(f"{path.relative_to(root)}:{n}: {part} includes a LibTorch header"
                                    f" (only src/torch/, the plugin, may)")
                m = INCLUDE.match(line)
                if not m or m.group(1) == part:
                    continue
                other = m.group(1)
                edges.setdefault((part, other), []).append(f"{path.relative_to(root)}:{n}")
                there = rank(other)
                if there is None:
                    problems.append(f"{path.relative_to(root)}:{n}: includes unknown part '{other}'")
                elif part in FRONT_ENDS and other == TORCH_PART:
                    problems.append(f"{path.relative_to(root)}:{n}: {part} includes the LibTorch plugin's"
                                    f" '{m.group(1)}/{m.group(2)}' (it is opened with dlopen, never linked)")
                elif there > here or other in TOP:
                    problems.append(f"{path.relative_to(root)}:{n}: {part} includes {other}"
                                    f" ('{m.group(1)}/{m.group(2)}'), which is above it")
    if args.graph:
        for (a, b), where in sorted(edges.items(), key=lambda e: (rank(e[0][0]), rank(e[0][1]) or 0)):
            print(f"{a} -> {b}  ({len(where)})")
    if not edges:
        problems.append(f"no include edges found under {root}: wrong --root?")  # not vacuous
    for p in problems:
        print(p, file=sys.stderr)
    if problems:
        print(f"check_layers: {len(problems)} problem(s); order: {' <- '.join(LAYERS)}", file=sys.stderr)
        return 1
    print(f"check_layers: {sum(map(len, edges.values()))} cross-part includes, none runs back up"
          f" ({' <- '.join(LAYERS)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
