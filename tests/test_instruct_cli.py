"""`lcmsp instruct` end to end: a timed script steers a running episode, offline (TALAR)."""

from __future__ import annotations

import json

from lcmsp.cli import main


def _segments(capsys) -> list[dict]:
    return [json.loads(line) for line in capsys.readouterr().out.splitlines() if line.startswith("{")]


def test_script_changes_the_style_at_its_steps(tmp_path, capsys):
    script = tmp_path / "script.tsv"
    script.write_text("0\tdribble forward into the attacking third\n25\tmove along the right wing\n")
    code = main(["instruct", "--scenario", "grf-single-player", "--checkpoint", "random", "--script", str(script),
                 "--max-steps", "50", "--json"])
    assert code == 0
    segments = _segments(capsys)
    assert [s["instruction"] for s in segments] == ["dribble forward into the attacking third", "move along the right wing"]
    assert [s["steps"] for s in segments] == [25, 25]
    assert segments[0]["style"] != segments[1]["style"]
    assert {"passes", "mean_x", "hold_ball"} <= set(segments[0]["metrics"])


def test_highway_segments_report_driving_metrics(tmp_path, capsys):
    script = tmp_path / "script.jsonl"
    script.write_text(json.dumps({"step": 10, "instruction": "slow down and stay in the right lane"}) + "\n")
    assert main(["instruct", "--scenario", "highway", "--checkpoint", "random", "--script", str(script),
                 "--max-steps", "30", "--json"]) == 0
    first, second = _segments(capsys)
    assert first["instruction"] is None and first["steps"] == 10
    assert second["instruction"].startswith("slow down")
    assert second["style"] != first["style"]
    assert 0.0 <= second["metrics"]["lane_change_action_ratio"] <= 1.0


def test_missing_checkpoint_is_a_clear_error(tmp_path, capsys):
    assert main(["instruct", "--scenario", "highway", "--checkpoint", str(tmp_path / "none"), "--script",
                 str(tmp_path / "x")]) == 2
    assert "no checkpoint" in capsys.readouterr().err
