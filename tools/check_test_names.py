#!/usr/bin/python3
"""Fails (exit 1) when a Catch2 test name holds a character ctest cannot pass through.

catch_discover_tests registers each TEST_CASE under its name in a CMake list, where ';'
separates items: a name with ';' is cut there, and ctest then runs a filter that matches no
test, which Catch2 reports as a success. Run by ctest as the test `test_names`.
"""
import argparse
import pathlib
import re
import sys

TEST_CASE = re.compile(r'TEST_CASE\(\s*((?:"(?:[^"\\]|\\.)*"\s*)+)', re.S)
LITERAL = re.compile(r'"((?:[^"\\]|\\.)*)"')


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=str(pathlib.Path(__file__).resolve().parent.parent),
                    help="repository root (default: this script's repository)")
    args = ap.parse_args()
    bad = []
    files = sorted(pathlib.Path(args.root, "tests").glob("*.cpp"))
    for path in files:
        for m in TEST_CASE.finditer(path.read_text()):
            name = "".join(LITERAL.findall(m.group(1)))
            if ";" in name:
                bad.append(f"{path.name}: {name}")
    for b in bad:
        print(f"check_test_names: ';' in a test name (ctest would run no test): {b}")
    if not files:
        print("check_test_names: no tests/*.cpp found", file=sys.stderr)
        return 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
