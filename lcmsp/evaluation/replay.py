"""Replays of evaluation episodes, written as GIF or MP4 (paper Figure 6).

Every frame is the env's own ``render()`` (``render_mode="rgb_array"``):

* **Football**: the env's 2D top-down drawing (:mod:`envs.football.render`)
  of the engine's raw observations, with the active instruction and style in
  the caption band under the pitch.
* **Highway**: highway-env's own renderer (offscreen) with the same caption
  band. highway-env draws nothing under ``SDL_VIDEODRIVER=dummy``, so the
  recorder switches an unset or ``dummy`` driver to SDL's ``offscreen`` one
  (no display needed).

:class:`ReplayRecorder` is a step hook for
:meth:`lcmsp.evaluation.episodes.EpisodeRunner.run`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

# The football drawing lives with the env, which renders with it; its names stay importable from here.
from envs.football.render import (  # noqa: F401
    BALL_RGB, BAND_RGB, OURS_RGB, THEIRS_RGB, FootballFrame, FootballRenderer, PitchLayout, caption_text,
    draw_caption,
)

FORMATS = ("gif", "mp4")


def add_caption(frame: np.ndarray, caption: str, height: int = 58) -> np.ndarray:
    """A rendered frame with a caption band below it (highway frames)."""
    from PIL import Image, ImageDraw

    base = Image.fromarray(np.asarray(frame, dtype=np.uint8))
    total = base.height + height
    image = Image.new("RGB", (base.width, total + total % 2), BAND_RGB)
    image.paste(base, (0, 0))
    draw_caption(ImageDraw.Draw(image), caption, base.width, base.height + 4, 8)
    return np.asarray(image, dtype=np.uint8)


class ReplayRecorder:
    """A step hook collecting one frame every ``every`` steps (and always the first), drawn by the env.

    The env must be built with ``render_mode="rgb_array"``. An env that draws its
    own caption band (``render_caption``, the football envs) gets ``caption``;
    another one's frames get the band added under them.
    """

    def __init__(self, caption: str = "", every: int = 1) -> None:
        if every < 1:
            raise ValueError(f"frame interval must be at least 1 step, got {every}")
        self.caption = caption
        self.every = every
        self.frames: list[np.ndarray] = []
        use_offscreen_sdl()

    def __call__(self, env: Any, step: int) -> None:
        if step % self.every:
            return
        if hasattr(env, "render_caption"):
            env.render_caption = self.caption
            frame = env.render()
        else:
            frame = add_caption(env.render(), self.caption)
        if frame is None:
            raise ValueError("the env drew no frame: build it with render_mode='rgb_array'")
        self.frames.append(np.asarray(frame, dtype=np.uint8))


def use_offscreen_sdl() -> None:
    """highway-env's viewer draws nothing under SDL's "dummy" driver (graphics.py disables itself);
    SDL's "offscreen" driver needs no display and draws. An unset or dummy driver is switched to it."""
    if os.environ.get("SDL_VIDEODRIVER", "dummy") == "dummy":
        os.environ["SDL_VIDEODRIVER"] = "offscreen"


def write_video(frames: Sequence[np.ndarray], path: str | Path, fps: float = 10.0) -> Path:
    """Write frames as ``.gif`` or ``.mp4`` (by the suffix); MP4 needs the imageio-ffmpeg package."""
    import imageio.v3 as iio

    path = Path(path)
    kind = path.suffix.lower().lstrip(".")
    if kind not in FORMATS:
        raise ValueError(f"replay file {path.name!r} must end in .gif or .mp4")
    if not frames:
        raise ValueError("no frames to write")
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    path.parent.mkdir(parents=True, exist_ok=True)
    stack = np.stack([np.asarray(f, dtype=np.uint8) for f in frames])
    if kind == "gif":
        iio.imwrite(path, stack, extension=".gif", duration=1000.0 / fps, loop=0)
        return path
    try:
        import imageio_ffmpeg  # noqa: F401
    except ModuleNotFoundError:
        raise ValueError("MP4 replays need the imageio-ffmpeg package (pip install imageio-ffmpeg); "
                         "or write a .gif") from None
    iio.imwrite(path, stack, extension=".mp4", fps=fps, codec="libx264")
    return path
