#!/usr/bin/python3
"""ctest torch_only_where_used: LibTorch (the plugin libnlinkrl_torch.so) is loaded only where
it is used. `nlinkrl --version`, `eval` of a shipped policy file, `export --format c` and
`import nlinkrl` + load_policy never map it; `eval --torchscript`, a foreign TorchScript file,
load_policy(torchscript=True), a training (its export) and the autograd backend load it and
work; a missing or broken plugin is one line with exit 2, only where it is needed.

The loaded libraries are read from the dynamic loader's own trace (LD_DEBUG=libs) and from
/proc/self/maps; each "not loaded" check has a "loaded" counterpart, so the check can fail.

  /usr/bin/python3 tests/python/test_torch_edges.py --nlinkrl build/nlinkrl --models models \\
      --pythonpath build/python"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import unittest
import zipfile

ARGS = None


def run(*args, env_extra=None):
    env = dict(os.environ, LD_DEBUG="libs")
    env.update(env_extra or {})
    done = subprocess.run([ARGS.nlinkrl, *map(str, args)], capture_output=True, text=True, env=env)
    # The loader's trace names every library it initialises; our own messages are the other lines.
    torch = any("libtorch_cpu.so" in line and "calling init" in line for line in done.stderr.splitlines())
    said = [l for l in done.stderr.splitlines() if not l.strip().split(":", 1)[0].strip().isdigit()]
    return done, torch, said


def python(code):
    env = dict(os.environ, PYTHONPATH=ARGS.pythonpath)
    done = subprocess.run(["/usr/bin/python3", "-c", code], capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise AssertionError(done.stderr)
    return done.stdout


MAPPED = "lambda: any(os.path.basename(l.split()[-1]).startswith('libtorch') for l in open('/proc/self/maps') if '/' in l)"


class NoTorch(unittest.TestCase):
    def test_version(self):
        done, torch, _ = run("--version")
        self.assertEqual(done.returncode, 0, done.stderr[-2000:])
        self.assertFalse(torch)

    def test_eval_shipped_files(self):
        for name in sorted(os.listdir(ARGS.models)):
            if not name.endswith(".pt"):
                continue
            with self.subTest(name):
                done, torch, _ = run("eval", os.path.join(ARGS.models, name))
                self.assertEqual(done.returncode, 0, done.stderr[-2000:])
                self.assertIn("Eigen fast path", done.stdout)
                self.assertFalse(torch)

    def test_torchscript_flag_loads_it(self):  # the counterpart: the trace does see LibTorch
        done, torch, _ = run("eval", "--torchscript", os.path.join(ARGS.models, "ppo_1link.pt"))
        self.assertEqual(done.returncode, 0, done.stderr[-2000:])
        self.assertIn("TorchScript module (--torchscript given)", done.stdout)
        self.assertIn("PASS", done.stdout)
        self.assertTrue(torch)

    def test_export_c(self):
        with tempfile.TemporaryDirectory() as d:
            done, torch, _ = run("export", os.path.join(ARGS.models, "ppo_2link.pt"), "--format", "c",
                                 "--out", os.path.join(d, "policy.h"))
            self.assertEqual(done.returncode, 0, done.stderr[-2000:])
            with open(os.path.join(d, "policy.h")) as f:
                self.assertIn("nlinkrl_policy", f.read())
            self.assertFalse(torch)

    def test_python_module(self):
        out = python(f"""
import os
mapped = {MAPPED}
import nlinkrl, numpy as np
a = mapped()
p = nlinkrl.load_policy({os.path.join(ARGS.models, 'ppo_2link.pt')!r})
s = np.zeros((4, 6)); s[:, 1] = 0.05
f = p(s)
b = mapped()
q = nlinkrl.load_policy({os.path.join(ARGS.models, 'ppo_2link.pt')!r}, torchscript=True)
g = q(s)
print(a, b, p.fast, mapped(), q.fast, float(abs(f - g).max()))
""").split()
        self.assertEqual(out[:5], ["False", "False", "True", "True", "False"])
        self.assertLess(float(out[5]), 1e-4)


class WithTorch(unittest.TestCase):
    def test_foreign_file(self):
        """A TorchScript module nlinkrl did not write (Python's torch.jit.script) with an LQR's
        meta.json: it runs through LibTorch and gives the LQR's forces."""
        try:
            import torch
        except ImportError:
            self.skipTest("python3-torch")
        lqr = os.path.join(ARGS.models, "lqr_1link.pt")
        meta = zipfile.ZipFile(lqr).read(next(n for n in zipfile.ZipFile(lqr).namelist() if n.endswith("extra/meta.json")))
        gain = json.loads(meta)["lqr"]["K"]

        class Foreign(torch.nn.Module):
            def __init__(self):
                super().__init__()
                self.k = torch.nn.Parameter(torch.tensor([gain], dtype=torch.float32), requires_grad=False)

            def forward(self, states):
                u = -(states.float() @ self.k.t())
                return torch.clamp(u, -12.0, 12.0)

        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "foreign.pt")
            torch.jit.save(torch.jit.script(Foreign()), path, _extra_files={"meta.json": meta})
            done, torch_loaded, _ = run("eval", path)
            self.assertEqual(done.returncode, 0, done.stderr[-2000:])
            self.assertIn("TorchScript module", done.stdout)
            self.assertTrue(torch_loaded)
            ours, _, _ = run("eval", lqr)
            self.assertEqual(done.stdout.splitlines()[-1], ours.stdout.splitlines()[-1])

    def test_training_and_autograd_backend(self):
        with tempfile.TemporaryDirectory() as d:
            config = os.path.join(d, "torch.toml")
            with open(config, "w") as f:
                f.write('[ppo]\nbackend = "torch"\n')
            for name, extra in (("eigen", []), ("torch", ["--config", config])):
                with self.subTest(name):
                    done, torch, _ = run("train", "--links", "1", "--seed", "0", "--max-steps", "2048", "--quiet",
                                         "--out", os.path.join(d, name), *extra)
                    self.assertEqual(done.returncode, 0, done.stderr[-2000:])
                    self.assertTrue(os.path.isfile(os.path.join(d, name, "policy.pt")))
                    self.assertTrue(torch)  # its export
                    done, torch, _ = run("eval", os.path.join(d, name, "policy.pt"), "--tests", "2")
                    self.assertEqual(done.returncode, 0, done.stderr[-2000:])
                    self.assertFalse(torch)  # its own file: the native reader


class MissingPlugin(unittest.TestCase):
    def check(self, plugin, reason):
        env = {"NLINKRL_TORCH_PLUGIN": plugin}
        done, _, said = run("eval", "--torchscript", os.path.join(ARGS.models, "ppo_1link.pt"), env_extra=env)
        self.assertEqual(done.returncode, 2)
        errors = [l for l in said if l.startswith("nlinkrl: error:")]
        self.assertEqual(len(errors), 1, said)
        self.assertIn(plugin, errors[0])
        self.assertIn(reason, errors[0])
        # Where LibTorch is not needed, nothing changes.
        done, torch, _ = run("eval", os.path.join(ARGS.models, "ppo_1link.pt"), env_extra=env)
        self.assertEqual(done.returncode, 0, done.stderr[-2000:])

    def test_missing(self):
        self.check("/nonexistent/libnlinkrl_torch.so", "is missing")

    def test_broken(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "libnlinkrl_torch.so")
            with open(path, "w") as f:
                f.write("not a shared library\n")
            self.check(path, "cannot be loaded")


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    ap.add_argument("--nlinkrl", required=True)
    ap.add_argument("--models", required=True)
    ap.add_argument("--pythonpath", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0], "-v", *rest])


if __name__ == "__main__":
    main()
