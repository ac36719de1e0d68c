"""Frames of the cart-pendulum as (H, W, 3) uint8 arrays, drawn with numpy alone (no
matplotlib): the rail with the chi_x limits, the cart, the links and their joints, and the
force as a bar under the cart. The same geometry as `nlinkrl animate` (phi_j relative,
counter-clockwise positive, tip at x - sum L_j sin(theta_j))."""
import numpy as np

__all__ = ["Renderer"]

BACKGROUND = (255, 255, 255)
RAIL = (90, 90, 90)
LIMIT = (200, 60, 60)
CART = (40, 40, 40)
LINKS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75)]
JOINT = (20, 20, 20)
FORCE = (188, 189, 34)


class Renderer:
    """Draws states of one system: Renderer(links, link_length, chi_x, force_max).draw(state, force)."""

    def __init__(self, links, link_length, chi_x, force_max=1.0, width=600, height=400):
        self.links, self.length, self.chi_x, self.force_max = int(links), float(link_length), float(chi_x), float(force_max)
        self.width, self.height = int(width), int(height)
        reach = self.links * self.length
        half = self.chi_x + reach
        self.scale = min(self.width / (2.0 * half), self.height / (2.15 * reach))
        self.rail_y = self.height // 2
        self.line = max(4, int(round(0.05 * self.scale * self.length)))
        base = np.empty((self.height, self.width, 3), dtype=np.uint8)
        base[:] = BACKGROUND
        base[self.rail_y - 1:self.rail_y + 2, :] = RAIL
        for side in (-1, 1):
            px = int(round(self._px(side * self.chi_x)))
            if 0 <= px < self.width:
                base[self.rail_y - 12:self.rail_y + 13, max(0, px - 1):px + 2] = LIMIT
        self.base = base
        yy, xx = np.mgrid[0:self.height, 0:self.width]
        self._yy, self._xx = yy.astype(np.float32), xx.astype(np.float32)

    def _px(self, x):
        return self.width / 2.0 + x * self.scale

    def _py(self, y):
        return self.rail_y - y * self.scale

    def _segment(self, img, x0, y0, x1, y1, half_width, colour):
        pad = half_width + 1
        c0 = max(0, int(min(x0, x1) - pad)); c1 = min(self.width, int(max(x0, x1) + pad) + 1)
        r0 = max(0, int(min(y0, y1) - pad)); r1 = min(self.height, int(max(y0, y1) + pad) + 1)
        if c0 >= c1 or r0 >= r1:
            return
        px, py = self._xx[r0:r1, c0:c1], self._yy[r0:r1, c0:c1]
        dx, dy = x1 - x0, y1 - y0
        n2 = dx * dx + dy * dy
        t = np.zeros_like(px) if n2 == 0 else np.clip(((px - x0) * dx + (py - y0) * dy) / n2, 0.0, 1.0)
        d2 = (px - (x0 + t * dx)) ** 2 + (py - (y0 + t * dy)) ** 2
        img[r0:r1, c0:c1][d2 <= half_width * half_width] = colour

    def draw(self, state, force=0.0):
        """One frame: state [x, phi1..phiN, xdot, ...] (anything non-finite draws as 0)."""
        s = np.nan_to_num(np.asarray(state, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
        img = self.base.copy()
        x = float(np.clip(s[0], -1e3, 1e3))
        cx, cy = self._px(x), self._py(0.0)
        cw, ch = max(14.0, 0.15 * self.scale * self.length), max(8.0, 0.08 * self.scale * self.length)
        c0, c1 = max(0, int(cx - cw)), min(self.width, int(cx + cw) + 1)
        r0, r1 = max(0, int(cy - ch)), min(self.height, int(cy + ch) + 1)
        if c0 < c1 and r0 < r1:
            img[r0:r1, c0:c1] = CART
        f = float(np.clip(force / self.force_max if self.force_max else 0.0, -1.0, 1.0))
        if f != 0.0 and c0 < c1:
            y = min(self.height - 4, int(cy + ch) + 6)
            a, b = sorted((int(cx), int(cx + f * 2 * cw)))
            img[y:y + 4, max(0, a):min(self.width, b + 1)] = FORCE
        theta, jx, jy = 0.0, x, 0.0
        hw = self.line / 2.0
        for j in range(self.links):
            theta += s[1 + j]
            nx, ny = jx - self.length * np.sin(theta), jy + self.length * np.cos(theta)
            self._segment(img, self._px(jx), self._py(jy), self._px(nx), self._py(ny), hw, LINKS[j % len(LINKS)])
            self._segment(img, self._px(jx), self._py(jy), self._px(jx), self._py(jy), hw * 1.6, JOINT)
            jx, jy = nx, ny
        self._segment(img, self._px(jx), self._py(jy), self._px(jx), self._py(jy), hw * 1.3, JOINT)
        return img

    @classmethod
    def for_options(cls, options, **size):
        """The renderer of a VectorEnv's `options` dict."""
        return cls(options["links"], options["link_length"] * options["length_scale"], options["chi_x"], options["force_max"], **size)
