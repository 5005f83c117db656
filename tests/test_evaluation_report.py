"""Tiny end-to-end `lcmsp compare` / `lcmsp evaluate` runs: every report file, regenerated from raw results.

DTP answers come from a loopback OpenAI-compatible server that returns each
instruction's own label (wrong on purpose for unseen instructions), so the
alignment numbers are known in advance; TALAR runs its shipped highway model.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from lcmsp import cli
from lcmsp.evaluation.episodes import RunConfig
from lcmsp.evaluation.style_eval import indicator_jobs
from lcmsp.evaluation.workers import run_jobs
from lcmsp.instructions import load_instructions
from lcmsp.llm.loopback import LoopbackLLMServer

HIGHWAY = {r.text: r for r in load_instructions("highway")}
TACTIC_TABLES = {
    "park_the_bus": {"win": 3, "goal": 2, "lose_goal": 10, "hold_ball": 3, "get_possession": 4, "formation": 1,
                     "spacing": 2, "pass": 4, "shot_type": -1, "move_type": -1},
    "all_out_attack": {"win": 10, "goal": 10, "lose_goal": 1, "hold_ball": 7, "get_possession": 8, "formation": 10,
                       "spacing": 8, "pass": 5, "shot_type": 0, "move_type": 2},
}
FIVE = {r.text: r for r in load_instructions("grf-5v5")}


def _reply(body: dict) -> str:
    instruction = re.search(r"Instruction: (.*)\nAnswer:\s*$", body["messages"][1]["content"]).group(1)
    if instruction in FIVE:
        table = TACTIC_TABLES.get(FIVE[instruction].tactic, {})
        return "Reading the tactic.\n```json\n" + json.dumps(table) + "\n```"
    record = HIGHWAY[instruction]
    table = dict(record.degrees())
    if record.type == "unseen":  # a translator that always misses held-out behaviours
        table = {key: (5 if key in ("speed", "ttc", "change_lane") else -1) for key in table}
    return "The label.\n```json\n" + json.dumps(table) + "\n```"


@pytest.fixture(scope="module")
def llm():
    with LoopbackLLMServer(_reply) as server:
        yield f"openai:loop@{server.base_url},retries=0"


def run_cli(monkeypatch, *argv: str) -> int:
    monkeypatch.setenv("MPLBACKEND", "Agg")
    return cli.main(list(argv))


def read_csv(path: Path) -> list[dict]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


def test_compare_writes_every_report_file_and_regenerates_from_raw(monkeypatch, tmp_path, llm) -> None:
    out = tmp_path / "report"
    code = run_cli(monkeypatch, "compare", "--translators", "dtp,talar", "--llm", llm, "--no-cache",
                   "--scenario", "highway", "--types", "normal,unseen", "--max-instructions", "2",
                   "--episodes", "1", "--seeds", "0,1", "--max-steps", "8", "--workers", "2", "--no-progress",
                   "--out", str(out))
    assert code == 0
    tables = ["table2", "alignment", "alignment_by_key", "execution", "execution_by_behaviour"]
    expected = [f"tables/{t}.{ext}" for t in tables for ext in ("csv", "json")]
    expected += ["plots/alignment.png", "plots/execution.png", "summary.md",
                 "raw/config.json", "raw/translations.jsonl", "raw/episodes.jsonl"]
    for name in expected:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    summary = (out / "summary.md").read_text()
    assert "![alignment](plots/alignment.png)" in summary and "![execution](plots/execution.png)" in summary
    alignment = {(r["translator"], r["type"]): r for r in read_csv(out / "tables/alignment.csv")}
    assert float(alignment[("dtp", "normal")]["exact_mean"]) == 1.0
    assert float(alignment[("dtp", "unseen")]["exact_mean"]) == 0.0
    assert float(alignment[("dtp", "total")]["exact_mean"]) == 0.5
    assert ("talar", "normal") in alignment
    episodes = (out / "raw/episodes.jsonl").read_text().splitlines()
    assert len(episodes) == 2 * 4 * 2  # translators x instructions x seeds (1 episode each)
    assert all(json.loads(line)["steps"] <= 8 for line in episodes)

    before = {name: (out / name).read_text() for name in expected if name.endswith((".csv", ".md"))}
    for name in before:
        (out / name).unlink()
    assert run_cli(monkeypatch, "compare", "--from-results", str(out)) == 0
    assert {name: (out / name).read_text() for name in before} == before


def test_tactics_give_figure_12_and_figure_5(monkeypatch, tmp_path, llm) -> None:
    out = tmp_path / "tactics"
    code = run_cli(monkeypatch, "evaluate", "execution", "--translator", "dtp", "--llm", llm, "--cache-dir",
                   str(tmp_path / "cache"), "--scenario", "grf-5v5", "--max-instructions", "1", "--repeats", "2",
                   "--episodes", "1", "--max-steps", "6", "--no-progress", "--out", str(out))
    assert code == 0
    for name in ("tables/tactic_styles.csv", "tables/tactic_metrics.csv", "plots/tactic_styles_dtp.png",
                 "plots/tactic_bars.png", "plots/tactic_radar.png"):
        assert (out / name).is_file(), name
    styles = {(r["tactic"], r["parameter"]): r for r in read_csv(out / "tables/tactic_styles.csv")}
    assert float(styles[("park_the_bus", "lose_goal")]["mean"]) == 1.0
    assert int(styles[("park_the_bus", "lose_goal")]["translations"]) == 2
    assert float(styles[("all_out_attack", "formation")]["mean"]) == 1.0
    # tactics the canned LLM gives no table for fail to translate: recorded, not run, the study goes on
    assert not any(tactic == "tiki_taka" for tactic, _ in styles)
    failed = [json.loads(line) for line in (out / "raw/translations.jsonl").read_text().splitlines()]
    failed = [r for r in failed if r["error"]]
    assert len(failed) == 4 * 2 and all("LLMError" in r["error"] for r in failed)
    assert "12 translations (8 failed)" in (out / "summary.md").read_text()
    metrics = read_csv(out / "tables/tactic_metrics.csv")
    assert sorted(r["tactic"] for r in metrics) == ["all_out_attack", "park_the_bus"]
    assert all(int(r["episodes"]) == 1 for r in metrics)


def test_style_study_and_bad_input(monkeypatch, tmp_path, capsys) -> None:
    out = tmp_path / "indicators"
    assert run_cli(monkeypatch, "evaluate", "indicators", "--scenario", "highway", "--params", "speed",
                   "--episodes", "1", "--seeds", "0,1", "--max-steps", "5", "--no-progress", "--out", str(out)) == 0
    rows = read_csv(out / "tables/indicators.csv")
    assert [float(r["value"]) for r in rows] == [0.0, 0.5, 1.0] and all(r["seeds"] == "2" for r in rows)
    assert (out / "plots/indicators.png").is_file()
    capsys.readouterr()
    assert run_cli(monkeypatch, "evaluate", "indicators", "--scenario", "highway", "--out", str(out)) == 2
    assert "is not empty" in capsys.readouterr().err
    assert run_cli(monkeypatch, "evaluate", "sweep", "--scenario", "highway", "--params", "lane_left",
                   "--out", str(tmp_path / "x")) == 2
    assert "Bool parameter" in capsys.readouterr().err
    assert run_cli(monkeypatch, "evaluate", "--from-results", str(tmp_path)) == 2
    assert "no saved results" in capsys.readouterr().err
    assert run_cli(monkeypatch, "compare", "--scenario", "highway") == 2
    assert "--translators is required" in capsys.readouterr().err


def test_records_do_not_depend_on_the_number_of_workers() -> None:
    jobs = indicator_jobs("highway", episodes=1, seeds=[0], params=["speed"])
    config = RunConfig(max_steps=6)
    one = [r.to_json() for r in run_jobs(jobs, config, workers=1, progress=False)]
    two = [r.to_json() for r in run_jobs(jobs, config, workers=2, progress=False)]
    assert one == two and [r["job"]["index"] for r in one] == [0, 1, 2]


def test_a_trained_checkpoint_is_evaluated_and_a_mismatched_one_refused(monkeypatch, tmp_path, capsys) -> None:
    run_dir = tmp_path / "run"
    assert cli.main(["train", "--scenario", "grf-single-player", "--run-dir", str(run_dir), "--updates", "1",
                     "--no-progress", "--rollout.num_workers", "1", "--rollout.envs_per_worker", "1",
                     "--rollout.trajectory_length", "8", "--rollout.batch_size", "8", "--torch_threads", "1"]) == 0
    out = tmp_path / "combinations"
    assert run_cli(monkeypatch, "evaluate", "combinations", "--scenario", "grf-single-player", "--policy",
                   str(run_dir / "policy.pt"), "--episodes", "1", "--max-steps", "4", "--no-progress",
                   "--out", str(out)) == 0
    rows = {r["set"]: r for r in read_csv(out / "tables/combinations.csv")}
    # Every distinct labelled navigate target of the dataset file, counted from the file itself.
    data = Path(__file__).resolve().parents[1] / "lcmsp/instructions/data/grf-single-player.jsonl"
    labelled = {json.dumps(r["target"], sort_keys=True) for r in map(json.loads, data.read_text().splitlines())
                if r.get("set") == "navigate" and r.get("target")}
    assert set(rows) == {"navigate", "shot"} and int(rows["navigate"]["targets"]) == len(labelled) > 16
    # One level down: a row per played target, and one per targeted parameter and asked value.
    assert len(read_csv(out / "tables/combination_targets.csv")) == sum(int(r["targets"]) for r in rows.values())
    assert {r["parameter"] for r in read_csv(out / "tables/criteria.csv")} >= {"move_dribble", "shot_goal_area"}
    capsys.readouterr()
    assert run_cli(monkeypatch, "evaluate", "combinations", "--scenario", "grf-two-player", "--policy",
                   str(run_dir / "policy.pt"), "--out", str(tmp_path / "other")) == 2
    assert "not grf-two-player" in capsys.readouterr().err
    assert not (tmp_path / "other").exists()



def test_held_out_selects_the_instructions_talar_never_trained_on() -> None:
    from baselines.talar.train import TrainConfig
    from lcmsp.evaluation.studies import StudyConfig, select_instructions
    from lcmsp.instructions import split

    records = load_instructions("highway")
    config = TrainConfig()
    parts = split(records, config.train_fraction, config.val_fraction, config.split_seed)
    trained = {r.id for r in parts.train + parts.val}
    held_out = select_instructions(StudyConfig(study="alignment", scenario="highway", translators=("talar",),
                                               held_out=True))
    assert {r.id for r in held_out} == {r.id for r in parts.test} and not trained & {r.id for r in held_out}
    unseen = select_instructions(StudyConfig(study="alignment", scenario="highway", translators=("talar",),
                                             held_out=True, types=("unseen",)))
    assert unseen and all(r.type == "unseen" for r in unseen)
    with pytest.raises(ValueError, match="no train/test split"):
        select_instructions(StudyConfig(study="alignment", scenario="grf-5v5", translators=("talar",), held_out=True))
