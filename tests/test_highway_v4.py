"""lcmsp/HighwayStyle-v4: the two-sided TTC term by hand, and v4 against v3 on the same drive."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from envs.highway.shield import FASTER, IDLE, LANE_LEFT, SLOWER
from envs.highway.style_env_v4 import HighwayStyleConfigV4, HighwayStyleEnvV4, target_ttc_s, ttc_term
from envs.scenarios import get_scenario


def test_the_ttc_term_pays_most_at_the_asked_headway_and_is_v1s_at_one():
    # Targets 4 / 7 / 10 s: inside Table 10's low (< 7.5), mid (6-9) and high (>= 8.5) ranges.
    assert [target_ttc_s(w, 4.0, 10.0) for w in (0.0, 0.5, 1.0)] == [4.0, 7.0, 10.0]
    assert ttc_term(4.0, 0.0, 0.2, 4.0, 10.0) == pytest.approx(0.2)
    assert ttc_term(10.0, 0.0, 0.2, 4.0, 10.0) == pytest.approx(0.2 * 0.4)  # 6 s too long
    assert ttc_term(1.0, 0.0, 0.2, 4.0, 10.0) == pytest.approx(0.2 * 0.7)  # 3 s too short
    assert ttc_term(7.0, 0.5, 0.2, 4.0, 10.0) > ttc_term(10.0, 0.5, 0.2, 4.0, 10.0)
    for ttc in (0.0, 2.5, 6.0, 10.0, 25.0):  # beyond the horizon counts as the horizon
        assert ttc_term(ttc, 1.0, 0.2, 4.0, 10.0) == pytest.approx(0.2 * min(ttc, 10.0) / 10.0)


def test_v4_drives_as_v3_and_differs_only_in_the_ttc_term():
    v3 = gym.make("lcmsp/HighwayStyle-v3").unwrapped
    v4 = gym.make("lcmsp/HighwayStyle-v4").unwrapped
    style = {"ttc": 0.0, "speed": 1.0}
    a, _ = v3.reset(seed=1, options={"style": style})
    b, _ = v4.reset(seed=1, options={"style": style})
    assert np.array_equal(a, b)
    seen_short = False
    for action in [FASTER] * 30 + [IDLE] * 30 + [LANE_LEFT, SLOWER] * 10:
        a, _, done_a, cut_a, info_a = v3.step(action)
        b, reward, done_b, cut_b, info_b = v4.step(action)
        assert np.array_equal(a, b) and (done_a, cut_a) == (done_b, cut_b)
        assert info_a["action_taken"] == info_b["action_taken"]
        ttc = info_b["ttc_s"]
        assert info_b["reward_terms"] == {**info_a["reward_terms"], "ttc": pytest.approx(ttc_term(ttc, 0.0, 0.2, 4.0, 10.0))}
        assert reward == pytest.approx(sum(info_b["reward_terms"].values()))
        seen_short |= ttc < 7.0
        if done_b or cut_b:
            break
    # v3 pays nothing for any TTC at a TTC style of 0; v4 pays for closing in.
    assert info_a["reward_terms"]["ttc"] == 0.0
    assert seen_short, "the drive never closed in on a car ahead: pick another seed"
    v3.close(), v4.close()


def test_the_scenario_offers_v4_and_refuses_a_low_target_beyond_the_horizon():
    assert 4 in get_scenario("highway").versions
    with pytest.raises(ValueError, match="ttc_low_s"):
        HighwayStyleEnvV4(HighwayStyleConfigV4(ttc_low_s=12.0))
