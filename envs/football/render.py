"""A 2D top-down drawing of a football match, from the engine's raw observations.

The pitch and its boxes, our team (team_0) in red and the opponents in blue as
circles, the ball in yellow, each player's recent movement as a trail, each
completed pass as a white line for a while, the score and step, and a caption
band under the pitch. ``FootballStyleEnv(render_mode="rgb_array")`` draws its
frames with it; so do the evaluation replays (:mod:`lcmsp.evaluation.replay`).
Drawing needs Pillow (the ``plots`` extra).
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from envs.football import pitch

OURS_RGB = (220, 30, 30)
THEIRS_RGB = (30, 80, 230)
BALL_RGB = (255, 220, 0)
PASS_RGB = (255, 255, 255)
GRASS_RGB = (40, 120, 50)
LINE_RGB = (235, 235, 235)
BAND_RGB = (20, 20, 20)
TEXT_RGB = (240, 240, 240)
HALF_WIDTH_Y = 0.42
CENTRE_CIRCLE_X = 9.15 * pitch.X_PER_M


@dataclass(frozen=True)
class FootballFrame:
    """What one replay frame shows, copied out of a raw observation (absolute frame, left team attacks +x)."""

    left: np.ndarray
    right: np.ndarray
    ball: np.ndarray
    owned_team: int
    """-1 nobody, 0 left, 1 right (gfootball's convention)."""
    owned_player: int
    score: tuple[int, int]
    """(left, right) goals."""
    step: int

    @classmethod
    def from_raw(cls, raw: Mapping[str, Any], step: int) -> "FootballFrame":
        try:
            return cls(np.array(raw["left_team"], dtype=np.float64), np.array(raw["right_team"], dtype=np.float64),
                       np.array(raw["ball"], dtype=np.float64), int(raw["ball_owned_team"]),
                       int(raw["ball_owned_player"]), (int(raw["score"][0]), int(raw["score"][1])), step)
        except KeyError as error:
            raise ValueError(f"raw observation lacks {error.args[0]!r}; give the engine's raw observation dict") from None


@dataclass(frozen=True)
class PitchLayout:
    """Where the pitch lies on the frame, in pixels."""

    width: int = 640
    """Frame width; the height follows from the pitch's proportions and the text bands."""
    margin: int = 16
    header: int = 26
    footer: int = 58

    def __post_init__(self) -> None:
        if self.width < 160:
            raise ValueError(f"replay width must be at least 160 pixels, got {self.width}")

    @property
    def pitch_width(self) -> int:
        return self.width - 2 * self.margin

    @property
    def pitch_height(self) -> int:
        return int(round(self.pitch_width * (2 * HALF_WIDTH_Y) / 2.0))

    @property
    def height(self) -> int:
        # even sizes keep video encoders happy
        total = self.header + 2 * self.margin + self.pitch_height + self.footer
        return total + total % 2

    def to_pixel(self, x: float, y: float) -> tuple[float, float]:
        """Pitch coordinates (x in [-1, 1], y in [-0.42, 0.42], +y down the screen as in gfootball) to pixels."""
        px = self.margin + (x + 1.0) / 2.0 * self.pitch_width
        py = self.header + self.margin + (y + HALF_WIDTH_Y) / (2 * HALF_WIDTH_Y) * self.pitch_height
        return px, py


@dataclass
class _PassTracker:
    """Turns ball ownership into pass lines: a teammate receiving the ball from another completes a pass."""

    hold_frames: int
    last_owner: tuple[int, int] | None = None
    release: tuple[float, float] | None = None
    lines: list[tuple[int, tuple[float, float], tuple[float, float], int]] = field(default_factory=list)

    def update(self, frame: FootballFrame) -> None:
        ball = (float(frame.ball[0]), float(frame.ball[1]))
        if frame.owned_team >= 0:
            owner = (frame.owned_team, frame.owned_player)
            if self.last_owner is not None and owner[0] == self.last_owner[0] and owner[1] != self.last_owner[1]:
                self.lines.append((owner[0], self.release or ball, ball, frame.step))
            self.last_owner, self.release = owner, ball
        self.lines = [line for line in self.lines if frame.step - line[3] < self.hold_frames]


class FootballRenderer:
    """Draws :class:`FootballFrame` s one after another, keeping trails and pass lines between them."""

    def __init__(self, our_side: str, layout: PitchLayout | None = None, trail_frames: int = 10,
                 pass_frames: int = 15, caption: str = "") -> None:
        if our_side not in ("left", "right"):
            raise ValueError(f"our_side must be 'left' or 'right', got {our_side!r}")
        self.our_side = our_side
        self.layout = layout or PitchLayout()
        self.caption = caption
        self._trail_frames = max(1, trail_frames)
        self._trails: dict[tuple[int, int], list[tuple[float, float]]] = {}
        self._passes = _PassTracker(pass_frames)

    def colour(self, team: int) -> tuple[int, int, int]:
        """Team 0 = left, 1 = right; ours red, theirs blue."""
        ours = 0 if self.our_side == "left" else 1
        return OURS_RGB if team == ours else THEIRS_RGB

    def draw(self, frame: FootballFrame) -> np.ndarray:
        """Take in ``frame`` and draw it."""
        self.observe(frame)
        return self.render(frame)

    def observe(self, frame: FootballFrame) -> None:
        """Update trails and pass lines with ``frame`` without drawing it (frames a replay skips)."""
        self._passes.update(frame)
        for team, players in ((0, frame.left), (1, frame.right)):
            for index, (x, y) in enumerate(players[:, :2]):
                trail = self._trails.setdefault((team, index), [])
                trail.append(self.layout.to_pixel(float(x), float(y)))
                del trail[:-self._trail_frames]

    def render(self, frame: FootballFrame) -> np.ndarray:
        """Draw ``frame`` with the trails and pass lines observed so far."""
        from PIL import Image, ImageDraw

        layout = self.layout
        image = Image.new("RGB", (layout.width, layout.height), BAND_RGB)
        draw = ImageDraw.Draw(image)
        self._draw_pitch(draw)
        for (team, _), trail in self._trails.items():
            faded = tuple(int(0.55 * c + 0.45 * g) for c, g in zip(self.colour(team), GRASS_RGB))
            if len(trail) > 1:
                draw.line(trail, fill=faded, width=2)
        for team, start, end, _ in self._passes.lines:
            draw.line([layout.to_pixel(*start), layout.to_pixel(*end)], fill=PASS_RGB, width=2)
        radius = max(3, layout.width // 110)
        for team, players in ((0, frame.left), (1, frame.right)):
            for index, (x, y) in enumerate(players[:, :2]):
                px, py = layout.to_pixel(float(x), float(y))
                owns = frame.owned_team == team and frame.owned_player == index
                draw.ellipse([px - radius, py - radius, px + radius, py + radius], fill=self.colour(team),
                             outline=BALL_RGB if owns else None, width=2 if owns else 0)
        bx, by = layout.to_pixel(float(frame.ball[0]), float(frame.ball[1]))
        ball_radius = max(2, radius * 2 // 3)
        draw.ellipse([bx - ball_radius, by - ball_radius, bx + ball_radius, by + ball_radius], fill=BALL_RGB)
        self._draw_text(draw, frame)
        return np.asarray(image, dtype=np.uint8)

    def _draw_pitch(self, draw) -> None:
        layout = self.layout
        left, top = layout.to_pixel(-1.0, -HALF_WIDTH_Y)
        right, bottom = layout.to_pixel(1.0, HALF_WIDTH_Y)
        draw.rectangle([left - layout.margin + 2, top - layout.margin + 2, right + layout.margin - 2,
                        bottom + layout.margin - 2], fill=GRASS_RGB)
        draw.rectangle([left, top, right, bottom], outline=LINE_RGB, width=2)
        cx, cy = layout.to_pixel(0.0, 0.0)
        draw.line([(cx, top), (cx, bottom)], fill=LINE_RGB, width=2)
        r = CENTRE_CIRCLE_X / 2.0 * layout.pitch_width
        draw.ellipse([cx - r, cy - r, cx + r, cy + r], outline=LINE_RGB, width=2)
        for sign in (-1.0, 1.0):
            for depth, half in ((pitch.PENALTY_AREA_X, pitch.PENALTY_AREA_HALF_WIDTH),
                                (pitch.GOAL_AREA_X, pitch.GOAL_AREA_HALF_WIDTH)):
                x0, y0 = layout.to_pixel(sign * depth, -half)
                x1, y1 = layout.to_pixel(sign * 1.0, half)
                draw.rectangle([min(x0, x1), y0, max(x0, x1), y1], outline=LINE_RGB, width=2)
            gx, gy0 = layout.to_pixel(sign * 1.0, -pitch.GOAL_HALF_WIDTH)
            _, gy1 = layout.to_pixel(sign * 1.0, pitch.GOAL_HALF_WIDTH)
            depth = layout.margin * 0.6
            draw.rectangle([gx + (0 if sign > 0 else -depth), gy0, gx + (depth if sign > 0 else 0), gy1],
                           outline=LINE_RGB, width=2)

    def _draw_text(self, draw, frame: FootballFrame) -> None:
        ours, theirs = (0, 1) if self.our_side == "left" else (1, 0)
        header = (f"team_0 (red, {self.our_side}) {frame.score[ours]} - {frame.score[theirs]} opponent (blue)"
                  f"    step {frame.step}")
        draw.text((self.layout.margin, 7), header, fill=TEXT_RGB)
        layout = self.layout
        draw_caption(draw, self.caption, layout.width, layout.height - layout.footer + 4, layout.margin)


def draw_caption(draw, text: str, width: int, top: int, margin: int) -> None:
    """Up to four wrapped lines of ``text`` from pixel row ``top`` (Pillow ``ImageDraw``)."""
    chars = max(20, (width - 2 * margin) // 6)
    for number, line in enumerate(textwrap.wrap(text, chars)[:4]):
        draw.text((margin, top + 13 * number), line, fill=TEXT_RGB)


def caption_text(instruction: str | None, style: Mapping[str, float]) -> str:
    """The instruction and every style value, for the caption band."""
    values = " ".join(f"{name}={value:.2f}" for name, value in style.items())
    return (f"\"{instruction}\"  |  " if instruction else "") + f"style: {values}"
