#!/usr/bin/python3
"""Draws what `nlinkrl animate` simulated: a GIF (Pillow) or MP4 (ffmpeg) of the cart-pendulum.

Usage: /usr/bin/python3 tools/animate.py SPEC.json --out run.gif|run.mp4

SPEC.json (written by `nlinkrl animate`) names the system (link lengths, f_cart, chi_x, dt),
the frames (seconds x fps) and per run its trajectory CSV (t, x, phi1.., xdot, phi1dot..,
force) and its test error of paper 2.3. The picture: rail with the +-chi_x limits, cart,
links, the force as an arrow scaled to +-f_cart, the time, the verdict in the last quarter,
and under it strip charts of x, phi1..phiN and the force. Two runs (--compare) are drawn
beside each other or overlaid. Nothing is simulated here. The output is written to a
temporary name and renamed by the C++ writer's rules (tools/atomic_output.py). Any failure is one line on stderr, "animate.py: error: ...".
"""
import argparse
import csv
import errno
import json
import os
import shutil
import subprocess
import sys


def fail(message):
    print(f"animate.py: error: {message}", file=sys.stderr)
    sys.exit(2)


try:
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, Rectangle
except ImportError as e:  # a fresh machine without tools/setup.sh
    package = {"PIL": "Pillow (apt-get install python3-pil)", "numpy": "numpy (apt-get install python3-numpy)"}
    fail(f"needs {package.get(e.name, 'matplotlib (apt-get install python3-matplotlib)')}")

from atomic_output import OutputError, write_output  # noqa: E402 (beside this script)

COLOURS = ["tab:blue", "tab:orange"]  # run 1, run 2
Q_COLOURS = ["k", "tab:purple", "tab:cyan", "tab:olive", "tab:brown", "tab:pink"]  # x, phi1..
CART_W, CART_H = 0.3, 0.16


def read_run(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    return header, data


def chain(state, n, lengths):
    """Joint and tip positions (cart pivot first); phi_j relative, phi > 0 counter-clockwise."""
    xs, ys = [state[0]], [0.0]
    theta = 0.0
    for j in range(n):
        theta += state[1 + j]
        xs.append(xs[-1] - lengths[j] * np.sin(theta))
        ys.append(ys[-1] + lengths[j] * np.cos(theta))
    return xs, ys


class Scene:
    """One pendulum panel: rail, cart, links, force arrow for one or more runs."""

    def __init__(self, ax, spec, runs, title):
        n, lengths = spec["links"], spec["lengths"]
        self.n, self.lengths, self.f_max = n, lengths, spec["force_max"]
        chi_x = spec["chi_x"]
        half, tall = Scene.extent(spec)
        ax.set_xlim(-half, half)
        ax.set_ylim(-0.45, tall - 0.45)
        ax.set_aspect("equal")
        ax.set_yticks([])
        ax.set_xlabel("x [m]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(title, fontsize=8)
        ax.plot([-half, half], [-CART_H / 2, -CART_H / 2], color="0.3", lw=1.5, zorder=1)
        for s in (-chi_x, chi_x):
            ax.plot([s, s], [-CART_H / 2 - 0.08, -CART_H / 2 + 0.08], color="tab:red", lw=1.5, zorder=1)
        self.arrow_scale = 0.6 * chi_x  # an arrow this long is f_cart
        self.items = []
        for run, colour, alpha in runs:
            cart = Rectangle((0, -CART_H / 2), CART_W, CART_H, fc=colour, ec="k", lw=0.8, alpha=alpha, zorder=3)
            ax.add_patch(cart)
            (links,) = ax.plot([], [], "-o", color=colour, lw=2.5, ms=3.5, alpha=alpha, zorder=4)
            arrow = FancyArrowPatch((0, 0), (0, 0), arrowstyle="-|>", mutation_scale=10, color="tab:green",
                                    lw=1.5, alpha=alpha, zorder=5)
            ax.add_patch(arrow)
            self.items.append((run, cart, links, arrow))
        self.time = ax.text(0.02, 0.96, "", transform=ax.transAxes, fontsize=8, va="top")
        self.verdicts = [ax.text(0.02, 0.89 - 0.07 * i, "", transform=ax.transAxes, fontsize=8, va="top",
                                 color=COLOURS[run["index"]]) for i, (run, _, _) in enumerate(runs)]

    @staticmethod
    def extent(spec):
        """Half the shown rail width and the shown height [m]: the rail to +-chi_x, the chain upright."""
        height = sum(spec["lengths"])
        return max(spec["chi_x"] + CART_W, 0.75 * height) + 0.15, height + 0.6

    def update(self, k, t, show_verdict, spec):
        self.time.set_text(f"t = {t:5.2f} s")
        for (run, cart, links, arrow), verdict in zip(self.items, self.verdicts):
            s, force = run["data"][k, 1:-1], run["data"][k, -1]
            cart.set_x(s[0] - CART_W / 2)
            xs, ys = chain(s, self.n, self.lengths)
            links.set_data(xs, ys)
            y = -CART_H / 2 - 0.2
            arrow.set_positions((s[0], y), (s[0] + self.arrow_scale * force / self.f_max, y))
            if show_verdict:
                e = run["error"]
                text = "blew up" if e is None else f"e = {e:.3g} {'<' if run['pass'] else '>='} {spec['max_test_error']:g}"
                verdict.set_text(f"{text}: {'pass' if run['pass'] else 'FAIL'}")
            else:
                verdict.set_text("")


def build(spec):
    runs = spec["runs"]
    n = spec["links"]
    for i, r in enumerate(runs):
        header, data = read_run(r["csv"])
        if data.ndim != 2 or data.shape[1] != 2 * n + 4:
            fail(f"{r['csv']}: expected {2 * n + 4} columns, got {data.shape}")
        r["data"], r["header"], r["index"] = data, header, i
    beside = len(runs) > 1 and spec["layout"] == "beside"
    panels = len(runs) if beside else 1
    # Size from the scene's aspect (rail width over chain height): a wide 2-link rail gets a
    # wide, low panel, a 3-link chain a taller one; the strips keep 0.8 in each.
    half, tall = Scene.extent(spec)
    aspect = 2 * half / tall
    panel_w = min(6.4 / panels if beside else 6.4, max(3.0, 2.0 * aspect))
    panel_h = min(3.2, panel_w / aspect)
    width = panels * panel_w + 0.8
    height = panel_h + 2 * 0.8 + 1.3
    dpi = 80
    # ffmpeg's yuv420p needs even pixel sizes
    px_w, px_h = 2 * round(width * dpi / 2), 2 * round(height * dpi / 2)
    fig = plt.figure(figsize=(px_w / dpi, px_h / dpi), dpi=dpi)
    grid = fig.add_gridspec(3, panels, height_ratios=[panel_h, 0.8, 0.8], hspace=0.5, left=0.6 / width,
                            right=1 - 0.2 / width, top=1 - 0.45 / height, bottom=0.45 / height, wspace=0.1)
    title = spec["title"] or spec["system"]
    fig.suptitle(title, fontsize=9)
    scenes = []
    if beside:
        for i, r in enumerate(runs):
            scenes.append(Scene(fig.add_subplot(grid[0, i]), spec, [(r, COLOURS[i], 1.0)], r["label"]))
    else:
        members = [(r, COLOURS[i], 1.0 if i == 0 else 0.55) for i, r in enumerate(runs)]
        label = " vs ".join(r["label"] for r in runs)
        scenes.append(Scene(fig.add_subplot(grid[0, :]), spec, members, label))
    ax_q = fig.add_subplot(grid[1, :])
    ax_f = fig.add_subplot(grid[2, :], sharex=ax_q)
    t_end = spec["seconds"]
    styles = ["-", "--"]
    names = ["x"] + [f"φ{j + 1}" for j in range(n)]
    lines = []
    for r in runs:
        t, data = r["data"][:, 0], r["data"]
        for i in range(n + 1):
            (l,) = ax_q.plot([], [], styles[r["index"]], color=Q_COLOURS[i % len(Q_COLOURS)], lw=1,
                             label=names[i] if r["index"] == 0 else None)
            lines.append((l, t, data[:, 1 + i]))
        (l,) = ax_f.plot([], [], styles[r["index"]], color=COLOURS[r["index"]], lw=1)
        lines.append((l, t, data[:, -1]))
    q_all = np.concatenate([r["data"][:, 1:n + 2].ravel() for r in runs])
    q_max = max(1e-3, float(np.max(np.abs(q_all[np.isfinite(q_all)]))) * 1.1)
    ax_q.set_ylim(-q_max, q_max)
    ax_q.set_ylabel("x [m], φ [rad]", fontsize=7)
    if len(runs) > 1:  # which line style is which run
        for r in runs:
            ax_q.plot([], [], styles[r["index"]], color="0.45", lw=1, label=r["label"].split(" ")[0])
    ax_q.legend(fontsize=6, loc="upper right", ncol=n + 1 + (len(runs) if len(runs) > 1 else 0), frameon=False)
    ax_f.set_ylim(-1.1 * spec["force_max"], 1.1 * spec["force_max"])
    ax_f.set_ylabel("force [N]", fontsize=7)
    ax_f.set_xlabel("t [s]", fontsize=7)
    ax_q.set_xlim(0, t_end)
    for ax in (ax_q, ax_f):
        ax.tick_params(labelsize=6)
        ax.axvspan(0.75 * t_end, t_end, color="0.92", zorder=0)  # the last quarter: where e is taken
    plt.setp(ax_q.get_xticklabels(), visible=False)
    return fig, scenes, lines, (px_w, px_h)


def render(spec, fig, scenes, lines, i):
    """Frame i (time i / fps, the trajectory's nearest step) as an RGB array."""
    t = i / spec["fps"]
    last = min(len(r["data"]) for r in spec["runs"]) - 1
    k = min(int(round(t / spec["dt"])), last)
    for scene in scenes:
        scene.update(k, t, t >= 0.75 * spec["seconds"], spec)
    for l, ts, ys in lines:
        l.set_data(ts[:k + 1], ys[:k + 1])
    fig.canvas.draw()
    return np.array(fig.canvas.buffer_rgba())[:, :, :3]


def frames(spec, fig, scenes, lines):
    for i in range(spec["frames"]):
        yield render(spec, fig, scenes, lines, i)


def write_gif(path, spec, frame_iter):
    from PIL import Image

    # One fixed palette for every frame: the colours drawn, each blended towards white and black
    # for the anti-aliased edges, and a grey ramp. No dithering noise between frames, so
    # Pillow's per-frame delta (it writes only the changed box) stays small.
    from matplotlib.colors import to_rgb

    base = [to_rgb(c) for c in COLOURS + Q_COLOURS[1:] + ["tab:green", "tab:red"]]
    entries = [(g, g, g) for g in np.linspace(0, 1, 16)]
    for c in base:
        entries += [tuple(w + (1 - w) * np.array(c)) for w in (0.0, 0.3, 0.6, 0.85)]
        entries.append(tuple(0.6 * np.array(c)))
    flat = [int(round(255 * v)) for e in entries for v in e]
    palette = Image.new("P", (1, 1))
    palette.putpalette(flat + flat[-3:] * (256 - len(entries)))
    images = [Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE) for rgb in frame_iter]
    duration = 1000.0 / spec["fps"]
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0,
                   optimize=False, disposal=1)


def write_mp4(path, spec, frame_iter, size):
    ffmpeg = shutil.which("ffmpeg")
    if not ffmpeg:
        fail("MP4 needs ffmpeg (apt-get install ffmpeg); a .gif needs only Pillow")
    cmd = [ffmpeg, "-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{size[0]}x{size[1]}",
           "-r", f"{spec['fps']:g}", "-i", "-", "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "28",
           "-movflags", "+faststart", "-f", "mp4", path]
    p = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        for rgb in frame_iter:
            p.stdin.write(np.ascontiguousarray(rgb).tobytes())
        p.stdin.close()
    except BrokenPipeError:
        pass
    err = p.stderr.read().decode(errors="replace").strip().splitlines()
    if p.wait() != 0:
        fail(f"ffmpeg failed: {err[-1] if err else 'exit ' + str(p.returncode)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    try:
        with open(a.spec) as f:
            spec = json.load(f)
    except (OSError, ValueError) as e:
        fail(f"cannot read {a.spec}: {e}")
    ext = os.path.splitext(a.out)[1]
    if ext not in (".gif", ".mp4"):
        fail(f"--out '{a.out}' must end in .gif or .mp4")
    if ext == ".gif":
        try:
            import PIL  # noqa: F401
        except ImportError:
            fail("GIF needs Pillow (apt-get install python3-pil)")
    fig, scenes, lines, size = build(spec)

    def draw(tmp):
        if ext == ".gif":
            write_gif(tmp, spec, frames(spec, fig, scenes, lines))
        else:
            write_mp4(tmp, spec, frames(spec, fig, scenes, lines), size)
        if os.path.getsize(tmp) == 0:
            raise OSError(errno.EIO, "the drawing wrote nothing")

    # nlinkrl names the temporary (and removes it if this script is killed); the C++ writer's
    # rules decide where the picture goes (a symlink followed, a device written through).
    try:
        write_output(a.out, draw, spec.get("tmp"))
    except OutputError as e:
        fail(str(e))


if __name__ == "__main__":
    main()
