#!/usr/bin/python3
"""ctest python_animate: `nlinkrl animate` writes a GIF and an MP4 of seconds x fps frames
(read back with Pillow and ffprobe), side by side and overlaid, and a missing piece
(ffmpeg, Pillow, matplotlib) is one line on stderr with exit code 2.

  /usr/bin/python3 tests/python/test_animate.py --nlinkrl build/nlinkrl --models models"""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

from PIL import Image

ARGS = None


def animate(*args, env=None):
    t0 = time.monotonic()
    done = subprocess.run([ARGS.nlinkrl, "animate", *map(str, args)], capture_output=True, text=True, env=env)
    return done, time.monotonic() - t0


def gif_frames(path):
    with Image.open(path) as im:
        return im.n_frames, im.size


def mp4_frames(path):
    out = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                          "stream=nb_read_frames,codec_name", "-of", "csv=p=0", path],
                         capture_output=True, text=True, check=True).stdout.strip()
    codec, frames = out.split(",")
    return int(frames), codec


class Animate(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="nlinkrl-animate-")
        self.policy = os.path.join(ARGS.models, "ppo_2link.pt")

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def test_gif_has_seconds_times_fps_frames(self):
        out = os.path.join(self.tmp, "run.gif")
        done, wall = animate(self.policy, "--seconds", 3, "--fps", 20, "--out", out)
        self.assertEqual(done.returncode, 0, done.stderr)
        frames, size = gif_frames(out)
        self.assertEqual(frames, 60)
        print(f"  gif 2 links 3 s x 20 fps: {os.path.getsize(out)} bytes, {wall:.1f} s, {size}", file=sys.stderr)
        self.assertEqual([f for f in os.listdir(self.tmp) if f != "run.gif"], [])  # no temporary left

    def test_mp4_has_seconds_times_fps_frames(self):
        if not shutil.which("ffprobe"):
            self.skipTest("ffprobe (Debian's ffmpeg) not installed")
        out = os.path.join(self.tmp, "run.mp4")
        done, wall = animate(self.policy, "--seconds", 2.5, "--fps", 30, "--out", out)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertEqual(mp4_frames(out), (75, "h264"))
        print(f"  mp4 2 links 2.5 s x 30 fps: {os.path.getsize(out)} bytes, {wall:.1f} s", file=sys.stderr)

    def test_compare_beside_and_overlaid(self):
        lqr = os.path.join(ARGS.models, "lqr_2link.pt")
        sizes = {}
        for layout in ("beside", "overlay"):
            out = os.path.join(self.tmp, f"{layout}.gif")
            done, _ = animate(self.policy, "--compare", lqr, "--layout", layout, "--seconds", 1, "--fps", 10,
                              "--out", out)
            self.assertEqual(done.returncode, 0, done.stderr)
            self.assertEqual(done.stdout.count(": pass") + done.stdout.count(": FAIL"), 2, done.stdout)
            frames, sizes[layout] = gif_frames(out)
            self.assertEqual(frames, 10)
        self.assertGreater(sizes["beside"][0], sizes["overlay"][0])  # two panels are wider

    def test_three_links_without_a_policy(self):
        out = os.path.join(self.tmp, "free.gif")
        done, _ = animate("--links", 3, "--force", 0, "--seconds", 1, "--fps", 8, "--out", out)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertEqual(gif_frames(out)[0], 8)

    def check_one_line(self, done, needle):
        self.assertEqual(done.returncode, 2, done.stdout + done.stderr)
        lines = done.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, done.stderr)
        self.assertTrue(lines[0].startswith("nlinkrl: error: "), lines[0])
        self.assertIn(needle, lines[0])

    def test_missing_ffmpeg_is_one_line(self):
        env = dict(os.environ, PATH="/nonexistent")
        out = os.path.join(self.tmp, "run.mp4")
        done, _ = animate(self.policy, "--seconds", 0.2, "--fps", 10, "--out", out, "--test-error", "positions",
                          env=env)
        self.check_one_line(done, "ffmpeg")
        self.assertFalse(os.path.exists(out))

    def test_missing_pillow_or_matplotlib_is_one_line(self):
        for module, needle in (("PIL", "Pillow"), ("matplotlib", "matplotlib")):
            fake = os.path.join(self.tmp, "fake-" + module)
            os.makedirs(os.path.join(fake, module))
            with open(os.path.join(fake, module, "__init__.py"), "w") as f:
                f.write(f"raise ImportError('no {module}', name='{module}')\n")
            env = dict(os.environ, PYTHONPATH=fake)
            out = os.path.join(self.tmp, "run.gif")
            done, _ = animate(self.policy, "--seconds", 0.2, "--fps", 10, "--out", out, "--test-error", "positions",
                              env=env)
            with self.subTest(module=module):
                self.check_one_line(done, needle)
                self.assertFalse(os.path.exists(out))


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    ap.add_argument("--nlinkrl", required=True)
    ap.add_argument("--models", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0], *rest], verbosity=2)


if __name__ == "__main__":
    main()
