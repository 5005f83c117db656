"""The controllability score on hand-built episode records, and one tiny end-to-end study."""

from __future__ import annotations

import numpy as np
import pytest

from lcmsp.evaluation import controllability
from lcmsp.evaluation.episodes import EpisodeJob, EpisodeRecord
from lcmsp.evaluation.report import load_results

HIGHWAY_STATS = dict(steps=400, average_speed_mps=25.0, average_ttc_s=8.0, lane_change_action_ratio=0.1,
                     lane_change_ratio=0.05, share_left=0.25, share_middle=0.5, share_right=0.25, crashed=False,
                     lane_changes_per_min=3.0)


def _record(index: int, param: str, value: float, **stats) -> EpisodeRecord:
    job = EpisodeJob(index=index, scenario="highway", study="controllability", style=(0.5, 0.5, 0.5, 0.0, 0.0, 0.0),
                     seed=0, episode=index, env_seed=index, tags={"param": param, "value": value})
    return EpisodeRecord(job, 400, False, {**HIGHWAY_STATS, **stats})


def _records() -> list[EpisodeRecord]:
    rng = np.random.default_rng(0)
    records = []
    spread = np.linspace(-2.0, 2.0, 8)
    for value in (0.0, 0.5, 1.0):
        for k in range(8):
            i = len(records)
            # Speed follows its setting, 20 -> 30 m/s, with 1 m/s of noise: it responds.
            records.append(_record(i, "speed", value, average_speed_mps=20.0 + 10.0 * value + rng.normal(0, 1.0)))
            # TTC moves the right way, but by 0.3 s where the criteria need 1 s: it does not respond.
            records.append(_record(i + 1, "ttc", value, average_ttc_s=7.0 + 0.3 * value + rng.normal(0, 0.05)))
            # Change lane is flat: the same spread of values at every setting.
            records.append(_record(i + 2, "change_lane", value, lane_changes_per_min=3.0 + spread[k]))
    for value in (0.0, 1.0):
        for _ in range(8):
            # The left lane share falls when asked for: the wrong direction.
            records.append(_record(len(records), "lane_left", value, share_left=0.4 - 0.3 * value + rng.normal(0, 0.02)))
    return records


def test_a_following_parameter_responds_and_flat_small_or_reversed_ones_do_not():
    results = {r.parameter: r for r in controllability.analyse(_records(), samples=500)}
    speed = results["speed"]
    assert speed.responds
    assert speed.rho_low > 0.5
    assert speed.settings[0.0][0] == pytest.approx(20.0, abs=0.8)
    assert speed.settings[1.0][0] == pytest.approx(30.0, abs=0.8)
    assert speed.settings[1.0][2] == 8
    ttc = results["ttc"]
    assert ttc.rho_low > 0.0 and ttc.difference == pytest.approx(0.3, abs=0.06)
    assert not ttc.responds  # significant, but smaller than the 1 s the criteria need
    flat = results["change_lane"]
    assert flat.rho == pytest.approx(0.0, abs=1e-9) and flat.rho_low < 0.0 < flat.rho_high
    assert not flat.responds
    reversed_lane = results["lane_left"]
    assert reversed_lane.rho < -0.5 and reversed_lane.difference == pytest.approx(-0.3, abs=0.03)
    assert not reversed_lane.responds
    assert controllability.summary_line(list(results.values())) == "controllable styles: 1 / 4"


def test_spearman_matches_a_hand_computed_value_with_ties():
    # x ranks: 1.5, 1.5, 3, 4; y ranks: 1, 3, 2, 4 -> Pearson of the ranks is 0.6325.
    x = np.array([0.0, 0.0, 0.5, 1.0])
    y = np.array([1.0, 3.0, 2.0, 4.0])
    assert controllability.spearman(x, y) == pytest.approx(0.6325, abs=1e-4)
    assert controllability.spearman(x, np.ones(4)) == 0.0


def test_bool_settings_switch_the_whole_group():
    from envs.styles import get_spec

    spec = get_spec("highway")
    drawn = spec.to_vector({"lane_right": 1}, fill_neutral=True)
    on = controllability.setting_style(spec, drawn, "lane_left", 1.0)
    off = controllability.setting_style(spec, drawn, "lane_left", 0.0)
    assert spec.to_dict(on)["lane_left"] == 1.0 and spec.to_dict(on)["lane_right"] == 0.0
    assert [spec.to_dict(off)[n] for n in ("lane_left", "lane_middle", "lane_right")] == [0.0, 0.0, 0.0]


def test_unknown_parameter_is_named():
    with pytest.raises(ValueError, match="grip"):
        controllability.controllability_jobs("highway", 1, [0], params=["grip"])


def test_tiny_study_end_to_end(tmp_path):
    import re
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path / "ctrl"
    script = Path(__file__).resolve().parents[1] / "benchmarks" / "controllability.py"
    done = subprocess.run([sys.executable, str(script), "--scenario", "grf-single-player", "--policy", "random",
                           "--episodes", "1", "--seeds", "0", "--max-steps", "20", "--out", str(out)],
                          capture_output=True, text=True, check=True)
    last = done.stdout.strip().splitlines()[-1]
    assert re.fullmatch(r"RESULT controllable_grf-single-player \d\.\d{3}", last)
    episodes = load_results(out).episodes
    # 10 Bool options, each on and with its group off.
    assert len(episodes) == 20
    assert {e.job.tags["param"] for e in episodes} == {
        "area_x_front", "area_x_middle", "area_x_back", "area_y_left", "area_y_centre", "area_y_right",
        "shot_goal_area", "shot_penalty_area", "move_run", "move_dribble"}
    summary = (out / "summary.md").read_text()
    assert "Controllability per style parameter (controllable styles: " in summary
    # The finished study scored again from its raw results alone, as the script's usage says.
    again = subprocess.run([sys.executable, str(script), "--from-results", str(out)],
                           capture_output=True, text=True, check=True)
    assert again.stdout.strip().splitlines()[-1] == last
