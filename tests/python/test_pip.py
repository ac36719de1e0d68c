#!/usr/bin/python3
"""ctest python_pip_install: `pip install .` and `pip install --no-build-isolation .` from the
repository root into a fresh venv made with --system-site-packages (Debian's python3-venv,
python3-pip, python3-setuptools; nothing downloaded: --no-index), then `import nlinkrl` from
another folder: the installed copy, its version equal to `nlinkrl --version`'s, its stubs and
py.typed, and the gymnasium.envs entry point. The CMake build folder given is reused.

  tests/python/test_pip.py --source . --build build --nlinkrl build/nlinkrl"""
import argparse
import os
import subprocess
import sys
import tempfile

ap = argparse.ArgumentParser()
ap.add_argument("--source", required=True)
ap.add_argument("--build", required=True)
ap.add_argument("--nlinkrl", required=True)
a = ap.parse_args()

try:
    import ensurepip  # noqa: F401  (python3-venv)
    import venv  # noqa: F401
except ImportError:
    print("test_pip.py: skipped: python3-venv is not installed")
    sys.exit(77)

want = subprocess.run([a.nlinkrl, "--version"], capture_output=True, text=True, check=True).stdout.split()[1]
env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PIP_INDEX_URL")}
env["NLINKRL_BUILD_DIR"] = os.path.abspath(a.build)
failed = 0
CHECK = """
import importlib.metadata as md, os, sys, nlinkrl
site = os.path.dirname(os.path.dirname(nlinkrl.__file__))
assert nlinkrl.__file__.startswith(sys.prefix), nlinkrl.__file__
here = os.path.dirname(nlinkrl.__file__)
assert all(os.path.exists(os.path.join(here, f)) for f in ("py.typed", "__init__.pyi", "_nlinkrl.pyi", "gym.py", "sb3.py"))
eps = [e for e in md.entry_points(group="gymnasium.envs") if e.name == "nlinkrl"]
assert eps and eps[0].value == "nlinkrl.gym:register_envs", eps
assert md.version("nlinkrl") == nlinkrl.__version__
obs, _ = nlinkrl.VectorEnv(links=2, num_envs=3).reset()
assert obs.shape == (3, 6)
print(nlinkrl.__version__)
"""
for flags in ([], ["--no-build-isolation"]):
    with tempfile.TemporaryDirectory() as tmp:
        venv_dir = os.path.join(tmp, "venv")
        subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", venv_dir], check=True)
        py = os.path.join(venv_dir, "bin", "python")
        done = subprocess.run([py, "-m", "pip", "install", "--no-index", "-q", *flags, os.path.abspath(a.source)],
                              capture_output=True, text=True, env=env, cwd=tmp)
        if done.returncode != 0:
            print(f"FAIL pip install {' '.join(flags)}: {done.stderr.strip()[-2000:]}")
            failed += 1
            continue
        other = os.path.join(tmp, "elsewhere")
        os.mkdir(other)
        got = subprocess.run([py, "-c", CHECK], capture_output=True, text=True, env=env, cwd=other)
        ok = got.returncode == 0 and got.stdout.strip() == want
        print(f"{'ok  ' if ok else 'FAIL'} pip install {' '.join(flags) or '(default)'} .: "
              f"nlinkrl.__version__ {got.stdout.strip() or got.stderr.strip()[-500:]} (nlinkrl --version: {want})")
        failed += not ok
sys.exit(1 if failed else 0)
