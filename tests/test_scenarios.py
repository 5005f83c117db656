"""The scenario registry: one object per scenario, and a new scenario added through the public API."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from envs import scenarios
from envs.scenarios import get_scenario, scenario_names
from envs.styles import get_spec
from lcmsp.cli import main
from marl.play import Hook, play
from marl.policy import load_policy
from tests import example_scenario

REPO = Path(__file__).resolve().parents[1]


def test_the_four_paper_scenarios_are_registered_with_their_specs_and_teams() -> None:
    assert scenario_names() == ("highway", "grf-single-player", "grf-two-player", "grf-5v5")
    assert get_scenario("highway").learner_team == "ego" and get_scenario("grf-5v5").learner_team == "team_0"
    assert [s for s in scenario_names() if get_scenario(s).has_criteria] == ["highway", "grf-single-player",
                                                                             "grf-two-player"]
    for name in scenario_names():
        scenario = get_scenario(name)
        assert scenario.spec is get_spec(name)
        assert set(scenario.indicators) == set(scenario.spec.names)
    with pytest.raises(ValueError, match="unknown scenario 'grf-7v7'; choose one of highway, grf-single-player"):
        get_scenario("grf-7v7")
    with pytest.raises(ValueError, match="grf-5v5 has no env version 4; it has v0, v1, v2, v3"):
        get_scenario("grf-5v5").make_env(4)


def test_a_scenario_pickles_as_the_registered_object() -> None:
    scenario = get_scenario("grf-two-player")
    assert pickle.loads(pickle.dumps(scenario)) is scenario


def test_no_scenario_name_is_branched_on_outside_the_registry() -> None:
    found = subprocess.run(["grep", "-rn", "--include=*.py", '== "highway"', "envs", "marl", "lcmsp", "baselines"],
                           cwd=REPO, capture_output=True, text=True).stdout.splitlines()
    assert [line for line in found if not line.startswith("envs/scenarios.py")] == []


def test_highway_plays_through_the_same_loop_as_football_and_a_hook_can_steer_it() -> None:
    scenario = get_scenario("highway")
    env = scenario.make_env(1)
    policy = load_policy("random", "highway", seed=0)
    slow, fast = np.array(scenario.spec.neutral()), np.array(scenario.spec.neutral())
    slow[scenario.spec.index("speed")], fast[scenario.spec.index("speed")] = 0.0, 1.0
    seen = []

    class SpeedUp(Hook):
        def before_step(self, env, step, observations) -> None:
            if step == 5:
                env.set_style("ego", fast)

    class Recording:
        def act(self, observations, deterministic=False):
            seen.append(float(observations["ego"]["style"][scenario.spec.index("speed")]))
            return policy.act(observations, deterministic=deterministic)

    try:
        result = play(env, Recording(), [SpeedUp()], seed=3, options={"styles": {"ego": slow}}, max_steps=8)
        assert env.style("ego")[scenario.spec.index("speed")] == 1.0
    finally:
        env.close()
    assert result.steps == 8 and not result.ended
    acted = seen
    assert acted == [0.0] * 5 + [1.0] * 3  # the policy acts on the new style at the step it arrives


@pytest.mark.slow
def test_a_new_scenario_registers_trains_and_evaluates_through_the_public_api(tmp_path, capsys) -> None:
    example_scenario.register()
    try:
        assert "grf-run-to-score" in scenario_names()
        env = get_scenario("grf-run-to-score").make_env(0)
        try:
            observations, _ = env.reset(seed=0, options={"styles": {"team_0": [1.0, 1.0, 0.0]}})
            assert list(observations) == ["team_0_player_0"]
            _, _, _, _, infos = env.step({"team_0_player_0": 13})  # sprint
            assert set(infos["team_0_player_0"]["reward_terms"]) == {"goal", "tempo", "wing_left", "wing_right"}
        finally:
            env.close()

        run_dir = tmp_path / "run"
        assert main(["train", "--scenario", "grf-run-to-score", "--run-dir", str(run_dir), "--updates", "2",
                     "--rollout.num_workers", "0", "--rollout.batch_size", "64", "--rollout.trajectory_length", "32",
                     "--network.hidden", "32", "--no-progress"]) == 0
        progress = [json.loads(line) for line in (run_dir / "progress.jsonl").read_text().splitlines()]
        assert [entry["update"] for entry in progress] == [1, 2]
        assert "tempo" in progress[-1]["term_returns"] or progress[-1]["episodes"] == 0

        out = tmp_path / "report"
        assert main(["evaluate", "controllability", "--scenario", "grf-run-to-score", "--policy",
                     str(run_dir / "policy.pt"), "--episodes", "1", "--max-steps", "20", "--no-progress",
                     "--out", str(out)]) == 0
        episodes = [json.loads(line) for line in (out / "raw" / "episodes.jsonl").read_text().splitlines()]
        studied = {episode["job"]["tags"]["param"] for episode in episodes}
        assert studied == {"tempo", "wing_left", "wing_right"}
        assert "tempo" in (out / "summary.md").read_text()
    finally:
        scenarios.unregister_scenario("grf-run-to-score")
    assert "grf-run-to-score" not in scenario_names()
    capsys.readouterr()


def test_registering_a_scenario_without_an_indicator_per_parameter_is_refused() -> None:
    from dataclasses import replace

    broken = replace(example_scenario.SCENARIO, indicators={"tempo": example_scenario.SCENARIO.indicators["tempo"]})
    with pytest.raises(ValueError, match="gives no indicator for wing_left, wing_right"):
        scenarios.register_scenario(broken)
    assert "grf-run-to-score" not in scenario_names()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__]))
