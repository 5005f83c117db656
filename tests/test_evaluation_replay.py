"""Replays: frame count and size, players drawn where the raw observation puts them, highway's own renderer."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from envs.styles import get_spec
from lcmsp import cli
from lcmsp.evaluation.episodes import EpisodeJob, EpisodeRunner, RunConfig
from lcmsp.evaluation.replay import (
    BALL_RGB, OURS_RGB, THEIRS_RGB, FootballFrame, FootballRenderer, PitchLayout, ReplayRecorder, write_video,
)
from tests.football_raw import raw_observation


def colour_share(image: np.ndarray, centre: tuple[float, float], colour: tuple[int, int, int], half: int = 5) -> float:
    x, y = int(round(centre[0])), int(round(centre[1]))
    box = image[y - half:y + half + 1, x - half:x + half + 1]
    return float(np.all(box == colour, axis=-1).mean())


def test_pitch_layout_maps_the_pitch_corners_to_known_pixels() -> None:
    layout = PitchLayout(width=640)
    assert layout.pitch_width == 608 and layout.pitch_height == 255
    assert layout.to_pixel(-1.0, -0.42) == (16.0, 42.0)
    assert layout.to_pixel(1.0, 0.42) == (624.0, 297.0)
    assert layout.to_pixel(0.0, 0.0) == (320.0, 169.5)
    assert layout.height == 26 + 32 + 255 + 58 + 1  # made even


def test_crafted_frame_draws_each_team_in_its_colour_at_its_position() -> None:
    raw = raw_observation(left=[(-0.95, 0.0), (0.5, 0.2)], right=[(0.95, 0.0), (-0.3, -0.25)],
                          ball=(0.0, 0.3, 0.1), owned_team=-1)
    renderer = FootballRenderer("right")  # team_0 plays right: the right team is red
    image = renderer.draw(FootballFrame.from_raw(raw, 0))
    layout = renderer.layout
    for x, y in raw["right_team"]:
        assert colour_share(image, layout.to_pixel(x, y), OURS_RGB) > 0.4
    for x, y in raw["left_team"]:
        assert colour_share(image, layout.to_pixel(x, y), THEIRS_RGB) > 0.4
    assert colour_share(image, layout.to_pixel(0.0, 0.3), BALL_RGB, half=1) == 1.0
    red = np.argwhere(np.all(image == OURS_RGB, axis=-1))
    centres = np.array([layout.to_pixel(x, y) for x, y in raw["right_team"]])[:, ::-1]
    assert np.min(np.linalg.norm(red[:, None, :] - centres[None], axis=-1), axis=1).max() <= 7  # nowhere else


def test_pass_between_teammates_draws_a_line() -> None:
    renderer = FootballRenderer("left", pass_frames=5)
    frames = [raw_observation(left=[(-0.9, 0.0), (0.0, 0.0), (0.4, 0.0)], right=[(0.9, 0.0)], ball=ball,
                              owned_team=team, owned_player=player)
              for ball, team, player in (((0.0, 0.0, 0.1), 0, 1), ((0.2, 0.0, 0.1), -1, -1), ((0.4, 0.0, 0.1), 0, 2))]
    for step, raw in enumerate(frames):
        image = renderer.draw(FootballFrame.from_raw(raw, step))
    mid = renderer.layout.to_pixel(0.2, 0.0)
    assert colour_share(image, mid, (255, 255, 255), half=0) == 1.0


def test_football_replay_frame_count_size_and_first_frame(tmp_path) -> None:
    first_raw = {}

    def hook(env, step):
        if step == 0:
            first_raw.update({k: np.array(v) for k, v in env.raw_observation().items()
                              if k in ("left_team", "right_team", "ball")})
        recorder(env, step)

    recorder = ReplayRecorder(caption="Dribble up the left wing")
    runner = EpisodeRunner(RunConfig(max_steps=12), render=True, render_width=480)
    spec = get_spec("grf-single-player")
    try:
        record = runner.run(EpisodeJob(0, "grf-single-player", "replay", tuple(spec.neutral()), 0, 0, 7), hook=hook)
    finally:
        runner.close()
    assert record.steps == 12 and len(recorder.frames) == 13
    layout = PitchLayout(width=480)
    first = recorder.frames[0]
    assert first.shape == (layout.height, 480, 3)
    ball = first_raw["ball"][:2]
    for team, colour in (("left_team", OURS_RGB), ("right_team", THEIRS_RGB)):
        for position in first_raw[team]:
            if np.linalg.norm(position - ball) > 0.03:  # the ball may sit on a player's circle
                assert colour_share(first, layout.to_pixel(*position), colour, half=3) > 0.4
    path = write_video(recorder.frames, tmp_path / "episode.gif")
    frames = iio.imread(path, index=None)
    assert frames.shape[:3] == (13, layout.height, 480)
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        write_video(recorder.frames, tmp_path / "episode.avi")


def test_highway_replay_uses_highway_envs_renderer(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # highway-env draws nothing under dummy; the recorder switches
    monkeypatch.setenv("MPLBACKEND", "Agg")
    out = tmp_path / "replay"
    code = cli.main(["evaluate", "replay", "--scenario", "highway", "--style", "speed=1,lane_right=1",
                     "--max-steps", "9", "--frame-every", "3", "--no-progress", "--out", str(out)])
    assert code == 0
    frames = iio.imread(out / "replays" / "seed0.gif", index=None)
    assert frames.shape[0] == 4  # steps 0, 3, 6, 9
    assert frames.shape[1:3] == (150 + 58, 600)  # highway-env's 600 x 150 screen plus the caption band
    road = frames[0, :150].astype(np.int64)
    assert road.std() > 10 and len(np.unique(road.reshape(-1, 3), axis=0)) > 5  # a drawn road, not a blank frame
    assert "replays/seed0.gif" in (out / "summary.md").read_text()
