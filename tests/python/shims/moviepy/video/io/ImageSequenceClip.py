"""ImageSequenceClip(frames, fps).write_videofile(path, logger=None): (H, W, 3) uint8 frames to
an H.264 MP4 through ffmpeg (the test stand-in for moviepy; see ../../__init__.py)."""
import subprocess

import numpy as np


class ImageSequenceClip:
    def __init__(self, frames, fps):
        self.frames, self.fps = [np.ascontiguousarray(f, dtype=np.uint8) for f in frames], fps

    def write_videofile(self, path, logger=None, **_):
        h, w = self.frames[0].shape[:2]
        cmd = ["ffmpeg", "-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
               "-r", str(self.fps), "-i", "-", "-c:v", "libx264", "-pix_fmt", "yuv420p", path]
        with subprocess.Popen(cmd, stdin=subprocess.PIPE) as p:
            for f in self.frames:
                p.stdin.write(f.tobytes())
            p.stdin.close()
            if p.wait() != 0:
                raise RuntimeError(f"ffmpeg failed writing {path}")
