"""The main job, `lcmsp demo`: instructions translated, the shipped policy played under each, episodes judged."""

from __future__ import annotations

import json

import numpy as np
import pytest

from envs.styles import get_spec
from lcmsp import cli
from lcmsp.demo import default_checkpoint, resolve_instructions, target_from_style
from lcmsp.llm.loopback import LoopbackLLMServer


def run_demo(monkeypatch, capsys, *argv: str) -> tuple[int, str, str]:
    monkeypatch.setattr(cli, "_COMMANDS", {"demo": cli._COMMANDS["demo"]})
    code = cli.main(["demo", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_offline_demo_runs_the_shipped_policy_and_judges_each_instruction(monkeypatch, capsys, tmp_path):
    monkeypatch.delenv("LCMSP_LLM", raising=False)
    assert default_checkpoint("grf-single-player").is_file()
    code, out, _ = run_demo(monkeypatch, capsys, "--episodes", "1", "--max-steps", "40", "--out", str(tmp_path))
    assert code == 0
    assert "translator talar (offline)" in out
    assert "Style table" in out and "area_x" in out and "move_type" in out
    assert out.count("criteria:") == 4
    result = json.loads((tmp_path / "demo.json").read_text())
    assert [item["instruction"] for item in result["instructions"]][0] == "Dribble down the left wing."
    for item in result["instructions"]:
        assert item["labelled"] and item["translator"] == "talar"
        (episode,) = item["episodes"]
        assert episode["steps"] == 40 and episode["success"] == all(episode["verdicts"].values())
        assert item["replay"].endswith(".gif")
    assert len(list((tmp_path / "replays").glob("*.gif"))) == 4


def test_with_an_llm_configured_the_demo_translates_with_dtp(monkeypatch, capsys, tmp_path):
    answer = '{"area_x": 2, "area_y": 1, "shot_type": -1, "move_type": -1}'  # back third, centre
    with LoopbackLLMServer(answer) as server:
        monkeypatch.setenv("LCMSP_LLM", f"openai:loop-model@{server.base_url},retries=0")
        monkeypatch.setenv("LCMSP_CACHE_DIR", str(tmp_path / "cache"))
        code, out, _ = run_demo(monkeypatch, capsys, "--checkpoint", "random", "--episodes", "2", "--max-steps", "20",
                                "--no-replay", "--out", str(tmp_path), "Sit deep in the middle of our half.")
        assert len(server.requests) == 1
    assert code == 0 and "translator dtp (LLM)" in out
    (item,) = json.loads((tmp_path / "demo.json").read_text())["instructions"]
    # Free text has no label: it is judged against what its translation asks for.
    assert not item["labelled"] and item["target"] == {"area_x_back": 1.0, "area_y_centre": 1.0}
    assert len(item["episodes"]) == 2 and item["replay"] is None
    assert set(item["episodes"][0]["verdicts"]) == {"area_x_back", "area_y_centre"}


def test_dataset_ids_and_texts_bring_their_labels():
    (by_id, record), (by_text, same), (free, none) = resolve_instructions(
        "grf-single-player", ["normal-034", "drop back into our defensive third.", "Do something fun."])
    assert by_id == "Drop back into our defensive third." and record.target == {"area_x_back": 1}
    assert same is not None and same.id == "normal-034" and none is None and free == "Do something fun."
    with pytest.raises(ValueError, match="no instruction 'normal-999'"):
        resolve_instructions("grf-single-player", ["normal-999"])


def test_target_read_off_a_style_keeps_switched_on_options_and_extreme_floats():
    spec = get_spec("highway")
    style = spec.to_vector({"speed": 1.0, "ttc": 0.5, "change_lane": 0.0, "lane_left": 1.0}, fill_neutral=True)
    assert target_from_style(spec, style) == {"speed": 1.0, "change_lane": 0.0, "lane_left": 1.0}
    assert target_from_style(get_spec("grf-single-player"), np.zeros(get_spec("grf-single-player").dim)) == {}


def test_bad_input_is_a_clear_error(monkeypatch, capsys, tmp_path):
    code, _, err = run_demo(monkeypatch, capsys, "--checkpoint", str(tmp_path / "none.pt"), "--out", str(tmp_path))
    assert code == 2 and "no trained policy at" in err and "--checkpoint random" in err
    code, _, err = run_demo(monkeypatch, capsys, "--episodes", "0", "--out", str(tmp_path))
    assert code == 2 and "episodes must be at least 1" in err


def test_match_plays_both_teams_with_one_policy(monkeypatch, capsys):
    monkeypatch.setattr(cli, "_COMMANDS", {"match": cli._COMMANDS["match"]})
    assert cli.main(["match", "--steps", "20", "--checkpoint", "random", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["policy"] == "random"
    assert {result["team_0"]["side"], result["team_1"]["side"]} == {"left", "right"}
    assert result["team_0"]["style"] != result["team_1"]["style"]


def test_match_plays_the_shipped_5v5_copy_greedily_unless_told_to_sample(monkeypatch, capsys):
    """The shipped 5v5 policy is a DAgger copy of the scripted squad, which plays well only on its most likely
    actions (docs/training.md, "How a policy acts"): its file says so and `lcmsp match` follows it."""
    monkeypatch.setattr(cli, "_COMMANDS", {"match": cli._COMMANDS["match"]})
    assert cli.main(["match", "--steps", "10", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["policy"].endswith("grf-5v5/policy.pt") and result["acting"] == "greedy"
    assert cli.main(["match", "--steps", "10", "--sample", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["acting"] == "sample"
