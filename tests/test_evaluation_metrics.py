"""Each evaluation metric on hand-made episode and translation records with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from envs.football.metrics import TeamStats
from envs.styles import get_spec
from lcmsp.evaluation import alignment, execution, style_eval
from lcmsp.evaluation.alignment import TranslationRecord
from lcmsp.evaluation.episodes import EpisodeJob, EpisodeRecord, episode_seed
from lcmsp.evaluation.metrics import flat_metrics, judge, succeeded
from lcmsp.evaluation.stats import mean_std


def highway_stats(speed=25.0, ttc=9.0, change=0.1, left=0.0, middle=1.0, right=0.0, crashed=False,
                  changes_per_min=3.0) -> dict:
    return {"steps": 100, "average_speed_mps": speed, "average_ttc_s": ttc, "lane_change_action_ratio": change,
            "lane_change_ratio": change, "share_left": left, "share_middle": middle, "share_right": right,
            "crashed": crashed, "lane_changes_per_min": changes_per_min}


def football_stats(steps=100, mean_x=0.5, mean_y=0.0, moves=None, goal_zones=(), hold=0, passes=0) -> dict:
    stats = TeamStats(steps=steps, sum_x=mean_x * steps, sum_y=mean_y * steps, hold_steps=hold, passes=passes,
                      goals_for=len(goal_zones), goal_shot_zones=list(goal_zones))
    stats.moves.update(moves or {})
    return stats.to_json()


def job(scenario="highway", study="execution", style=None, seed=0, episode=0, target=None, **tags) -> EpisodeJob:
    spec = get_spec(scenario)
    return EpisodeJob(0, scenario, study, tuple(style if style is not None else spec.neutral()), seed, episode,
                      1, target, tags)


# ------------------------------------------------------------------ judging
def test_highway_verdicts_follow_table_10_and_a_crash_fails_everything() -> None:
    fast_right = {"speed": 1.0, "lane_right": 1.0}
    assert judge("highway", fast_right, highway_stats(speed=29.0, right=0.6, middle=0.4)) == {
        "speed": True, "lane_right": True}
    assert succeeded("highway", fast_right, highway_stats(speed=29.0, right=0.6, middle=0.4))
    assert not succeeded("highway", fast_right, highway_stats(speed=24.0, right=0.6, middle=0.4))
    assert not succeeded("highway", fast_right, highway_stats(speed=29.0, right=0.6, middle=0.4, crashed=True))
    # Change Lane counts completed changes per minute; a command ratio alone decides nothing.
    assert succeeded("highway", {"change_lane": 0.0}, highway_stats(change=0.9, changes_per_min=0.0))
    assert not succeeded("highway", {"change_lane": 0.0}, highway_stats(change=0.0, changes_per_min=3.0))


def test_football_verdicts_from_a_recorded_team_record() -> None:
    target = {"area_x_front": 1.0, "move_dribble": 1.0}
    stats = football_stats(mean_x=0.6, moves={"dribble": 9, "run": 1})
    assert judge("grf-single-player", target, stats) == {"area_x_front": True, "move_dribble": True}
    assert succeeded("grf-single-player", target, stats)
    assert not succeeded("grf-single-player", target, football_stats(mean_x=0.6, moves={"dribble": 7, "run": 3}))
    assert succeeded("grf-two-player", {"shot_goal_area": 1.0}, football_stats(goal_zones=["goal_area"]))
    assert not succeeded("grf-two-player", {"shot_goal_area": 1.0}, football_stats(goal_zones=["penalty_area"]))
    assert flat_metrics("grf-two-player", football_stats(hold=80, passes=11))["hold_ball"] == pytest.approx(0.8)


def test_judging_refuses_what_cannot_be_judged() -> None:
    with pytest.raises(ValueError, match="5v5"):
        judge("grf-5v5", {"win": 1.0}, {})
    with pytest.raises(ValueError, match="nothing to judge"):
        judge("highway", {}, highway_stats())


# ---------------------------------------------------------------- alignment
def translation(style, target, type_="normal", repeat=0, iid="a", translator="t", scenario="highway") -> TranslationRecord:
    spec = get_spec(scenario)
    vector = None if style is None else list(spec.to_vector(style, fill_neutral=True))
    return TranslationRecord(translator, scenario, iid, "text", type_, "set-1", repeat, vector, target)


def test_alignment_exact_and_level_match_per_type_and_repeat() -> None:
    fast = {"speed": 1.0, "change_lane": 1.0}
    records = [
        # repeat 0: a exact, b level only (0.9 is in the high band), c wrong, d exact (unseen)
        translation(fast, fast, iid="a"),
        translation({"speed": 0.9, "change_lane": 1.0}, fast, iid="b"),
        translation({"speed": 0.0}, fast, iid="c"),
        translation({"ttc": 1.0, "lane_right": 1}, {"ttc": 1.0, "lane_right": 1.0}, type_="unseen", iid="d"),
        # repeat 1: every normal one exact, the unseen one failed to translate
        translation(fast, fast, iid="a", repeat=1),
        translation(fast, fast, iid="b", repeat=1),
        translation(fast, fast, iid="c", repeat=1),
        translation(None, {"ttc": 1.0, "lane_right": 1.0}, type_="unseen", iid="d", repeat=1),
    ]
    rows = {r["type"]: r for r in alignment.alignment_rows(records)}
    assert list(rows) == ["normal", "unseen", "total"]
    normal = rows["normal"]
    assert normal["exact_mean"] == pytest.approx((1 / 3 + 1) / 2)
    assert normal["exact_std"] == pytest.approx(np.std([1 / 3, 1], ddof=1))
    assert normal["level_mean"] == pytest.approx((2 / 3 + 1) / 2)
    assert rows["unseen"]["exact_mean"] == pytest.approx(0.5) and rows["unseen"]["failed"] == 1
    assert rows["total"]["exact_mean"] == pytest.approx((2 / 4 + 3 / 4) / 2)
    keys = {r["key"]: r["match_rate"] for r in alignment.key_rows(records)}
    assert keys["speed"] == pytest.approx(5 / 8) and keys["lane_preference"] == pytest.approx(7 / 8)


def test_tactic_style_distribution() -> None:
    spec = get_spec("grf-5v5")
    records = [TranslationRecord("dtp", "grf-5v5", f"p{k}", "t", "abstract", "tactics", 0,
                                 list(spec.to_vector({"lose_goal": value}, fill_neutral=True)), None, "park_the_bus")
               for k, value in enumerate((1.0, 0.8, 0.9))]
    rows = {r["parameter"]: r for r in alignment.tactic_style_rows(records)}
    assert rows["lose_goal"]["mean"] == pytest.approx(0.9)
    assert rows["lose_goal"]["median"] == pytest.approx(0.9)
    assert rows["lose_goal"]["min"] == pytest.approx(0.8) and rows["win"]["std"] == 0.0


# ---------------------------------------------------------------- execution
def test_execution_success_over_seeds_counts_untranslated_instructions_as_failures() -> None:
    fast = {"speed": 1.0}
    translations = [translation(fast, fast, iid="a"), translation(None, fast, iid="b")]
    good, bad = highway_stats(speed=29.0), highway_stats(speed=20.0)
    records = [EpisodeRecord(job(seed=seed, episode=k, target=fast, translator="t", instruction_id="a"), 100, False, stats)
               for seed, k, stats in ((0, 0, good), (0, 1, good), (1, 0, good), (1, 1, bad))]
    (normal, total) = execution.execution_rows(translations, records, seeds=[0, 1])
    # seed 0: a 2/2, b 0 -> 0.5; seed 1: a 1/2, b 0 -> 0.25
    assert normal["success_mean"] == pytest.approx(0.375)
    assert normal["success_std"] == pytest.approx(np.std([0.5, 0.25], ddof=1))
    assert normal["untranslated"] == 1 and normal["episodes"] == 4 and total["type"] == "total"
    (behaviour,) = execution.behaviour_rows(records)
    assert behaviour["parameter"] == "speed" and behaviour["met_rate"] == pytest.approx(0.75)


def test_execution_jobs_share_episode_seeds_between_translators() -> None:
    fast = {"speed": 1.0}
    translations = [translation(fast, fast, translator="dtp"), translation({"speed": 0.0}, fast, translator="talar")]
    jobs = execution.execution_jobs(translations, episodes=2, seeds=[3, 4])
    assert len(jobs) == 8 and [j.index for j in jobs] == list(range(8))
    by_translator = {t: [j.env_seed for j in jobs if j.tags["translator"] == t] for t in ("dtp", "talar")}
    assert by_translator["dtp"] == by_translator["talar"] and len(set(by_translator["dtp"])) == 4
    assert jobs[0].env_seed == episode_seed(3, "a", 0)


def test_tactic_metrics_are_min_max_normalised_over_tactics() -> None:
    def record(tactic: str, goals: int) -> EpisodeRecord:
        stats = TeamStats(steps=10, goals_for=goals).to_json()
        return EpisodeRecord(job("grf-5v5", "tactics", translator="dtp", tactic=tactic), 10, True, stats)

    rows = {r["tactic"]: r for r in execution.tactic_metric_rows(
        [record("all_out_attack", 4), record("all_out_attack", 2), record("park_the_bus", 0), record("balanced_play", 1)])}
    assert rows["all_out_attack"]["score"] == 3.0
    assert rows["all_out_attack"]["score_norm"] == 1.0 and rows["park_the_bus"]["score_norm"] == 0.0
    assert rows["balanced_play"]["score_norm"] == pytest.approx(1 / 3)
    assert rows["park_the_bus"]["passes_norm"] == 0.5  # no spread


# ------------------------------------------------------------ style studies
def test_indicator_runs_fix_the_target_and_draw_the_rest() -> None:
    jobs = style_eval.indicator_jobs("highway", episodes=2, seeds=[0], params=["speed", "lane_left"])
    assert len(jobs) == 3 * 2 + 2 * 2
    spec = get_spec("highway")
    for j in jobs:
        style = np.asarray(j.style)
        assert style[spec.index(j.tags["param"])] == j.tags["value"]
        if j.tags["param"] == "lane_left" and j.tags["value"] == 1.0:
            assert style[spec.index("lane_middle")] == 0 and style[spec.index("lane_right")] == 0
    others = {np.asarray(j.style)[spec.index("ttc")] for j in jobs}
    assert len(others) == len(jobs)  # drawn per episode


def test_indicator_rows_mean_and_std_over_seeds_with_scale() -> None:
    records = [EpisodeRecord(job(study="indicators", seed=seed, param="lane_left", value=1.0), 100, False,
                             highway_stats(left=left)) for seed, left in ((0, 0.2), (0, 0.4), (1, 0.5))]
    (row,) = style_eval.indicator_rows(records)
    assert row["unit"] == "%" and row["mean"] == pytest.approx((30 + 50) / 2)
    assert row["std"] == pytest.approx(np.std([30.0, 50.0], ddof=1))
    rate = [EpisodeRecord(job(study="indicators", param="change_lane", value=1.0), 100, False,
                          highway_stats(changes_per_min=7.5))]
    (row,) = style_eval.indicator_rows(rate)
    assert row["unit"] == "/min" and row["mean"] == pytest.approx(7.5)


def played(target: dict, set_name: str, label: str, stats: dict, **job_fields) -> EpisodeRecord:
    """A combination episode of ``target`` (Table 11) that ended with ``stats``."""
    return EpisodeRecord(job(study="combinations", target=target, set=set_name, label=label, **job_fields), 100,
                         False, stats)


def test_combination_rows_per_set() -> None:
    a, b = {"speed": 1.0, "change_lane": 1.0}, {"ttc": 1.0, "lane_right": 1.0}
    records = [
        played(a, "set-1", "a", highway_stats(speed=29.0, changes_per_min=7.5)),
        played(a, "set-1", "a", highway_stats(speed=29.0, changes_per_min=3.0), episode=1),
        played(b, "set-3", "b", highway_stats(ttc=9.5, right=0.9, middle=0.1)),
    ]
    rows = {r["set"]: r for r in style_eval.combination_rows(records)}
    assert rows["set-1"]["success_mean"] == 0.5 and rows["set-3"]["success_mean"] == 1.0
    assert rows["set-1"]["meta_behaviours"] == "speed, change_lane"


def test_per_target_and_per_criterion_rows_show_which_style_failed() -> None:
    fast_changing, slow = {"speed": 1.0, "change_lane": 1.0}, {"speed": 0.0}
    records = [
        # Fast enough, too few changes: the target fails on change_lane alone.
        played(fast_changing, "set-1", "fast", highway_stats(speed=29.0, changes_per_min=3.0)),
        played(fast_changing, "set-1", "fast", highway_stats(speed=28.0, changes_per_min=7.5), seed=1),
        # A crash fails every criterion of its target, whatever the metrics say.
        played(slow, "set-1", "slow", highway_stats(speed=20.0, crashed=True)),
        EpisodeRecord(job(study="indicators", param="speed", value=1.0), 100, False, highway_stats(speed=20.0)),
    ]
    targets = {r["target"]: r for r in style_eval.combination_target_rows(records)}
    assert targets["fast"]["success_mean"] == 0.5 and targets["fast"]["seeds"] == 2
    assert targets["slow"]["success_mean"] == 0.0 and targets["slow"]["episodes"] == 1
    criteria = {(r["parameter"], r["value"]): r for r in style_eval.criterion_rows(records)}
    assert set(criteria) == {("speed", 1.0), ("change_lane", 1.0), ("speed", 0.0)}
    assert criteria[("speed", 1.0)]["met_mean"] == 1.0 and criteria[("speed", 1.0)]["indicator_mean"] == 28.5
    assert criteria[("change_lane", 1.0)]["met_mean"] == 0.5
    assert criteria[("change_lane", 1.0)]["indicator_mean"] == pytest.approx((3.0 + 7.5) / 2)
    assert criteria[("speed", 0.0)]["met_mean"] == 0.0 and criteria[("speed", 0.0)]["indicator_mean"] == 20.0
    # Highway's precondition is no crash: the crashed episode is the only one that broke it.
    assert criteria[("speed", 0.0)]["precondition_failed"] == 1.0
    assert criteria[("speed", 1.0)]["precondition_failed"] == 0.0


def test_extreme_styles_follow_d43_baseline() -> None:
    spec = get_spec("grf-5v5")
    rows = style_eval.extreme_styles(spec)
    assert len(rows) == 2 * len(spec.float_params) + 5
    labels = {label: style for label, _, _, style in rows}
    goal_one = labels["goal-1"]
    assert goal_one[spec.index("goal")] == 1.0 and goal_one[spec.index("win")] == 0.5
    assert goal_one[spec.index("move_sprint")] == 1.0 and goal_one[spec.index("shot_goal_area")] == 1.0
    dribble = labels["move_dribble"]
    assert [dribble[spec.index(n)] for n in ("move_run", "move_dribble", "move_sprint")] == [0.0, 1.0, 0.0]
    # highway's lane group is exclusive: its options stay off in the baseline
    assert style_eval.baseline_style(get_spec("highway")).tolist() == pytest.approx([0.5, 0.5, 0.5, 0, 0, 0])


def test_extremes_rows_can_be_picked_and_the_baseline_played_on_its_own() -> None:
    spec = get_spec("grf-5v5")
    rows = style_eval.extreme_styles(spec, ["baseline", "formation", "move_sprint"])
    assert [label for label, _, _, _ in rows] == ["baseline", "formation-0", "formation-1", "move_sprint"]
    assert rows[0][3].tolist() == style_eval.baseline_style(spec).tolist()
    # Table 12 itself has no baseline row
    assert "baseline" not in {label for label, _, _, _ in style_eval.extreme_styles(spec)}
    jobs = style_eval.extreme_jobs("grf-5v5", 3, (0,), ["baseline"])
    assert len(jobs) == 3 and len({job.env_seed for job in jobs}) == 3
    with pytest.raises(ValueError, match="'formaton'.*baseline"):
        style_eval.extreme_styles(spec, ["formaton"])


def test_sweep_values_and_rows() -> None:
    values = style_eval.sweep_values(0.05)
    assert len(values) == 21 and values[1] == 0.05 and values[-1] == 1.0
    with pytest.raises(ValueError, match="evenly"):
        style_eval.sweep_values(0.3)
    with pytest.raises(ValueError, match="Bool"):
        style_eval.sweep_jobs("grf-5v5", 1, [0], params=["move_run"])
    records = [EpisodeRecord(job("grf-5v5", "sweep", seed=seed, param="goal", value=value), 10, True,
                             TeamStats(steps=10, goals_for=goals).to_json())
               for seed, value, goals in ((0, 0.0, 0), (1, 0.0, 2), (0, 1.0, 3), (1, 1.0, 3))]
    rows = style_eval.sweep_rows(records)
    assert [(r["value"], r["mean"]) for r in rows] == [(0.0, 1.0), (1.0, 3.0)]
    assert rows[0]["std"] == pytest.approx(math.sqrt(2)) and rows[0]["metric"] == "score"


def test_mean_std_conventions() -> None:
    assert mean_std([0.5]) == (0.5, 0.0)
    assert mean_std([1.0, 3.0]) == (2.0, pytest.approx(math.sqrt(2)))
    with pytest.raises(ValueError):
        mean_std([])
