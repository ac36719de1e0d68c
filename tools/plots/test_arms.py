#!/usr/bin/python3
"""ctest `python_arms_table`: tools/plots/arms.py on two small hand-made arms whose paired
statistics are worked out below by hand, plus its row filter and its refusals."""
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def write(path, rows, extra=""):
    with open(path, "w") as f:
        f.write("cell," + (extra + "," if extra else "") + "seed,success,timesteps,wall_s\n")
        for i, r in enumerate(rows):
            f.write(f"{i},{r}\n")


def arms(*args):
    p = subprocess.run([sys.executable, os.path.join(HERE, "arms.py"), *args], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def row(out, name):
    lines = [l for l in out.splitlines() if l.startswith(f"| {name} |")]
    assert len(lines) == 1, out
    return [c.strip() for c in lines[0].strip("|").split("|")]


def main():
    with tempfile.TemporaryDirectory() as d:
        check(d)
    print("arms.py: paired table, filter and refusals as worked out by hand")


def check(d):
    # Reference a: 1000, 2000, 3000, all successful. Arm b: 1100, 1900, and a failure at its
    # budget 3300. Differences b - a: +100, -100, +300 -> mean 100, sample sd
    # sqrt((0² + 200² + 200²) / 2) = 200, SE 200/√3 = 115.47; reference mean 2000 -> +5.0 ± 5.8 %.
    # b: mean 2100, sd sqrt((1000² + 200² + 1200²) / 2) = 1113.6, SE 642.9; successes 1100, 1900.
    write(f"{d}/a.csv", ["1,true,1000,1", "2,true,2000,1", "3,true,3000,1"])
    write(f"{d}/b.csv", ["x,1,true,1100,1", "x,2,true,1900,1", "x,3,false,3300,1", "y,1,true,5,1"], extra="arm")
    code, out = arms("--arm", "a", f"{d}/a.csv", "--arm", "b", f"{d}/b.csv::arm=x")
    assert code == 0, out
    a, b = row(out, "a"), row(out, "b")
    assert a[1].startswith("3/3 ") and a[2] == "2 000 ± 577" and a[5] == "–", a
    assert b[1].startswith("2/3 "), b
    assert b[2] == "2 100 ± 643", b
    assert b[3] == "1 500" and b[4] == "1 500", b
    assert b[5] == "100 ± 115 (+5.0 ± 5.8 %)", b
    assert b[6] == "1 / 2 / 0", b  # faster / slower / equal

    # Without the filter arm b has seed 1 twice: refused, not silently merged.
    code, out = arms("--arm", "a", f"{d}/a.csv", "--arm", "b", f"{d}/b.csv")
    assert code != 0 and "seed 1 appears twice" in out, out
    code, out = arms("--arm", "a", f"{d}/a.csv", "--arm", "b", f"{d}/b.csv::nope=1")
    assert code != 0 and "no column 'nope'" in out, out
    code, out = arms("--arm", "a", f"{d}/a.csv", "--ref", "c")
    assert code != 0 and "no such arm" in out, out


if __name__ == "__main__":
    main()
