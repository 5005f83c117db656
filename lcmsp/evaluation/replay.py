"""Replays of evaluation episodes, written as GIF or MP4 (paper Figure 6).

* **Football**: the env's 2D top-down drawing (:mod:`envs.football.render`)
  of the engine's raw observations, with the active instruction and style in
  the caption band under the pitch.
* **Highway**: highway-env's own renderer (``render_mode="rgb_array"``,
  offscreen) with the same caption band. highway-env draws nothing under
  ``SDL_VIDEODRIVER=dummy``, so the recorder switches an unset or ``dummy``
  driver to SDL's ``offscreen`` one (no display needed).

:class:`ReplayRecorder` is a step hook for
:meth:`lcmsp.evaluation.episodes.EpisodeRunner.run`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Sequence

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
    """A step hook collecting one replay frame every ``every`` steps (and always the first)."""

    def __init__(self, scenario: str, caption: str = "", width: int = 640, every: int = 1) -> None:
        if every < 1:
            raise ValueError(f"frame interval must be at least 1 step, got {every}")
        self.scenario = scenario
        self.caption = caption
        self.width = width
        self.every = every
        self.frames: list[np.ndarray] = []
        self._renderer: FootballRenderer | None = None
        if scenario == "highway" and os.environ.get("SDL_VIDEODRIVER", "dummy") == "dummy":
            # highway-env's viewer draws nothing under SDL's "dummy" driver (graphics.py disables
            # itself); SDL's "offscreen" driver needs no display and draws.
            os.environ["SDL_VIDEODRIVER"] = "offscreen"

    def __call__(self, env: Any, step: int) -> None:
        if self.scenario == "highway":
            if step % self.every == 0:
                self.frames.append(add_caption(env.render(), self.caption))
            return
        if step == 0:
            self._renderer = FootballRenderer(env.team_side("team_0"), PitchLayout(width=self.width),
                                              caption=self.caption)
        frame = FootballFrame.from_raw(env.raw_observation(), step)
        # Trails and passes follow every step; only every `every`-th step is drawn.
        if step % self.every == 0:
            self.frames.append(self._renderer.draw(frame))
        else:
            self._renderer.observe(frame)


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
