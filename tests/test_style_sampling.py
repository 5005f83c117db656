"""Evaluation-like style sampling for training episodes."""

from __future__ import annotations

import numpy as np

from envs.styles import StyleGenerator, get_spec
from marl.rollout import EnvGroup


def test_eval_like_styles_put_floats_at_0_half_or_1_and_at_most_one_exclusive_option_on():
    spec = get_spec("grf-5v5")
    generator = StyleGenerator(spec, seed=0)
    floats = [spec.index(p.name) for p in spec.float_params]
    seen = set()
    for _ in range(300):
        style = generator.sample_eval_like()
        spec.validate(style)
        seen |= set(style[floats].tolist())
    assert seen == {0.0, 0.5, 1.0}
    highway = get_spec("highway")
    lanes = [highway.index(n) for n in ("lane_left", "lane_middle", "lane_right")]
    counts = np.array([StyleGenerator(highway, seed=s).sample_eval_like()[lanes].sum() for s in range(400)])
    assert set(counts.tolist()) == {0.0, 1.0}
    assert 0.15 < np.mean(counts == 0) < 0.35  # none on with probability 1/4


def test_an_env_group_draws_eval_like_styles_for_the_share_it_is_given():
    def styles(share):
        kwargs = {"style_eval_share": share} if share else {}
        group = EnvGroup("highway", 1, {"env_version": 1, **kwargs}, run_seed=3)
        try:
            out = []
            for boundary in range(40):
                group.start(boundary, 0, ["self"], ["self"])
                out.append(group._current[0].style[0].copy())
            return np.array(out)
        finally:
            group.close()

    floats = slice(0, 3)  # speed, ttc, change_lane
    always = styles(1.0)
    assert np.isin(always[:, floats], [0.0, 0.5, 1.0]).all()
    never = styles(0.0)
    assert not np.isin(never[:, floats], [0.0, 0.5, 1.0]).any()
    half = styles(0.5)
    eval_like = np.isin(half[:, floats], [0.0, 0.5, 1.0]).all(axis=1)
    assert 0.25 < eval_like.mean() < 0.75
