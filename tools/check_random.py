#!/usr/bin/env python3
"""Fails (exit 1) when src/ uses a <random> distribution: their numbers differ between standard
libraries, so every draw goes through util/random.hpp's own functions (run by ctest)."""
import pathlib
import re
import sys

USE = re.compile(r"std::\w+_distribution")
root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parent.parent)
hits = [f"{p}:{i}: {line.strip()}" for p in sorted((root / "src").rglob("*.[ch]pp"))
        for i, line in enumerate(p.read_text().splitlines(), 1) if USE.search(line)]
print("\n".join(hits) if hits else f"no <random> distribution in {root / 'src'}")
sys.exit(1 if hits else 0)
