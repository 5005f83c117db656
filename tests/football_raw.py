"""Crafted raw gfootball observations (the engine's own dict format) for event and reward tests."""

from __future__ import annotations

import numpy as np


def raw_observation(
    left: list[tuple[float, float]],
    right: list[tuple[float, float]],
    ball: tuple[float, float, float] = (0.0, 0.0, 0.1),
    ball_direction: tuple[float, float, float] = (0.0, 0.0, 0.0),
    owned_team: int = -1,
    owned_player: int = -1,
    score: tuple[int, int] = (0, 0),
    steps_left: int = 100,
    game_mode: int = 0,
    left_sticky: list[list[int]] | None = None,
    right_sticky: list[list[int]] | None = None,
    left_controlled: list[int] | None = None,
    right_controlled: list[int] | None = None,
) -> dict:
    """A raw observation; player 0 of each team is its goalkeeper, agents control players 1.."""
    n_left, n_right = len(left), len(right)
    left_controlled = left_controlled if left_controlled is not None else list(range(1, n_left))
    right_controlled = right_controlled if right_controlled is not None else list(range(1, n_right))
    zeros = [0] * 10
    return {
        "left_team": np.array(left, dtype=np.float64),
        "right_team": np.array(right, dtype=np.float64),
        "left_team_direction": np.zeros((n_left, 2)),
        "right_team_direction": np.zeros((n_right, 2)),
        "left_team_tired_factor": np.zeros(n_left),
        "right_team_tired_factor": np.zeros(n_right),
        "left_team_active": np.ones(n_left, dtype=bool),
        "right_team_active": np.ones(n_right, dtype=bool),
        "left_team_yellow_card": np.zeros(n_left, dtype=bool),
        "right_team_yellow_card": np.zeros(n_right, dtype=bool),
        "left_team_roles": np.array([0] + [9] * (n_left - 1)),
        "right_team_roles": np.array([0] + [1] * (n_right - 1)),
        "ball": np.array(ball, dtype=np.float64),
        "ball_direction": np.array(ball_direction, dtype=np.float64),
        "ball_rotation": np.zeros(3),
        "ball_owned_team": owned_team,
        "ball_owned_player": owned_player,
        "left_agent_controlled_player": left_controlled,
        "right_agent_controlled_player": right_controlled,
        "left_agent_sticky_actions": [np.array(s, dtype=np.uint8) for s in (left_sticky or [zeros] * len(left_controlled))],
        "right_agent_sticky_actions": [np.array(s, dtype=np.uint8) for s in (right_sticky or [zeros] * len(right_controlled))],
        "score": list(score),
        "steps_left": steps_left,
        "game_mode": game_mode,
    }
