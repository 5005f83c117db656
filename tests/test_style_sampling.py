"""Evaluation-like style sampling for training episodes."""

from __future__ import annotations

import numpy as np
import pytest

from envs.styles import StyleGenerator, get_spec
from marl.envgroup import EnvGroup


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


def _highway_record(**fields):
    base = dict(steps=400, average_speed_mps=25.0, average_ttc_s=8.0, lane_change_action_ratio=0.0,
                lane_change_ratio=0.0, share_left=0.0, share_middle=1.0, share_right=0.0, crashed=False,
                lane_changes_per_min=0.0)
    return {**base, **fields}


def test_lag_tracker_weights_the_settings_that_fail_their_criterion():
    from marl.style_sampling import LagTracker

    spec = get_spec("highway")
    tracker = LagTracker("highway", decay=0.5, floor=0.05)
    fast = spec.to_vector({"speed": 1.0, "change_lane": 0.0, "ttc": 0.3}, fill_neutral=True)
    # 29 m/s meets speed=1 ("high": 27.5-32.5); no lane change meets change_lane=0; ttc 0.3 is no setting.
    for _ in range(6):
        tracker.record(fast, _highway_record(average_speed_mps=29.0))
    slow = spec.to_vector({"speed": 0.0, "lane_left": 1}, fill_neutral=True)
    for _ in range(6):
        tracker.record(slow, _highway_record(average_speed_mps=29.0))  # too fast for speed=0, never in the left lane
    assert tracker.success["speed=1"] == pytest.approx(1 - 0.5 ** 6)
    assert tracker.success["change_lane=0"] == pytest.approx(1 - 0.5 ** 6)
    assert tracker.success["speed=0"] == 0.0 and tracker.success["lane_left=1"] == 0.0
    assert "ttc=0.3" not in tracker.success
    weights = tracker.weights()
    assert sum(weights.values()) == pytest.approx(1.0)
    # failure + floor: 1.05 for an untried or failing setting, 0.05 + 0.5**6 for one that met it six times.
    assert weights["speed=0"] / weights["speed=1"] == pytest.approx(1.05 / (0.05 + 0.5 ** 6))
    # The slow style's neutral Floats were played too: TTC 8 s meets "mid", no lane change misses it.
    assert tracker.success["ttc=0.5"] == pytest.approx(1 - 0.5 ** 6)
    assert weights["change_lane=0.5"] == weights["speed=0"]


def test_lagging_styles_play_the_drawn_setting_with_its_group_off_around_it():
    from marl.style_sampling import lagging_style

    spec = get_spec("grf-single-player")
    generator = StyleGenerator(spec, seed=0)
    for _ in range(20):
        style = spec.to_dict(lagging_style(spec, generator, {"area_x_back=1": 1.0}))
        assert style["area_x_back"] == 1.0 and style["area_x_front"] == style["area_x_middle"] == 0.0


def test_adaptive_share_is_refused_where_there_are_no_criteria():
    from marl.config import TrainConfig

    with pytest.raises(ValueError, match="grf-5v5 has none"):
        TrainConfig.for_scenario("grf-5v5", **{"styles.adaptive_share": 0.3})


def test_a_run_with_the_adaptive_share_tracks_lags_and_resumes_them(tmp_path):
    from marl.checkpoint import load_file
    from marl.config import TrainConfig
    from marl.trainer import Trainer

    def config(updates):
        return TrainConfig.for_scenario(
            "highway", updates=updates, checkpoint_every=1, env_version=1,
            **{"rollout.num_workers": 0, "rollout.envs_per_worker": 2, "rollout.trajectory_length": 64,
               "rollout.batch_size": 256, "network.hidden": 16, "network.style_hidden": 8,
               "styles.adaptive_share": 0.5, "styles.eval_share": 0.2})

    trainer = Trainer(config(1), tmp_path, tensorboard=False)
    try:
        trainer.run(progress=False)
        assert trainer.history[-1].episodes > 0
        lags = trainer.lags.state_dict()
    finally:
        trainer.close()
    # Every finished episode played one setting per Float near 0 / 0.5 / 1 and per option on.
    assert sum(lags["episodes"].values()) >= trainer.history[-1].episodes
    assert load_file(tmp_path / "checkpoint.pt")["style_lags"] == lags
    resumed = Trainer(config(2), tmp_path, resume=True, tensorboard=False)
    try:
        assert resumed.lags.state_dict() == lags
    finally:
        resumed.close()


def test_the_traffic_curriculum_sets_the_training_roads_and_may_change_on_resume(tmp_path):
    from marl.config import TrainConfig
    from marl.trainer import Trainer

    def config(updates, vehicles):
        return TrainConfig.for_scenario(
            "highway", updates=updates, checkpoint_every=1, env_version=1,
            **{"rollout.num_workers": 0, "rollout.envs_per_worker": 1, "rollout.trajectory_length": 32,
               "rollout.batch_size": 32, "network.hidden": 16, "network.style_hidden": 8,
               "styles.traffic_vehicles": vehicles})

    def road_of(trainer):
        env = trainer.collector.workers[0].group.adapters[0].env.inner
        return env.config.vehicles_count, len(env.sim.road.vehicles) - 1  # the ego is one of them

    trainer = Trainer(config(1, 5), tmp_path, tensorboard=False)
    try:
        trainer.run(progress=False)
        assert road_of(trainer) == (5, 5)
    finally:
        trainer.close()
    resumed = Trainer(config(2, 20), tmp_path, resume=True, tensorboard=False)  # annealed by hand, as the docs say
    try:
        assert resumed.config.styles.traffic_vehicles == 20
        assert road_of(resumed) == (20, 20)
    finally:
        resumed.close()
    default = TrainConfig.for_scenario("highway", env_version=1)
    assert default.styles.traffic_vehicles == 0  # 0: the env's own 50, the paper's traffic


def test_the_curriculum_can_start_on_an_empty_road_and_resume_into_traffic(tmp_path):
    from marl.config import TrainConfig
    from marl.trainer import Trainer

    def config(updates, **styles):
        return TrainConfig.for_scenario(
            "highway", updates=updates, checkpoint_every=1, env_version=2,
            **{"rollout.num_workers": 0, "rollout.envs_per_worker": 1, "rollout.trajectory_length": 32,
               "rollout.batch_size": 32, "network.hidden": 16, "network.style_hidden": 8,
               **{f"styles.{k}": v for k, v in styles.items()}})

    trainer = Trainer(config(1, empty_road=True), tmp_path, tensorboard=False)
    try:
        trainer.run(progress=False)
        env = trainer.collector.workers[0].group.adapters[0].env.inner
        assert env.sim.road.vehicles == [env.sim.vehicle]  # the ego alone
    finally:
        trainer.close()
    resumed = Trainer(config(2, traffic_vehicles=3), tmp_path, resume=True, tensorboard=False)
    try:
        assert len(resumed.collector.workers[0].group.adapters[0].env.inner.sim.road.vehicles) == 4
    finally:
        resumed.close()
    with pytest.raises(ValueError, match="empty_road leaves no other vehicle on the road"):
        config(1, empty_road=True, traffic_vehicles=5)


def test_the_pass_start_curriculum_reaches_the_training_envs_and_may_change_on_resume(tmp_path):
    from marl.config import TrainConfig
    from marl.trainer import Trainer

    def config(updates, share):
        return TrainConfig.for_scenario(
            "grf-two-player", updates=updates, checkpoint_every=1, env_version=1,
            **{"rollout.num_workers": 0, "rollout.envs_per_worker": 1, "rollout.trajectory_length": 16,
               "rollout.batch_size": 32, "network.hidden": 16, "network.style_hidden": 8,
               "styles.pass_start_share": share})

    def share_of(trainer):
        return trainer.collector.workers[0].group.adapters[0].env._init_kwargs["pass_start_share"]

    trainer = Trainer(config(1, 0.5), tmp_path, tensorboard=False)
    try:
        trainer.run(progress=False)
        assert share_of(trainer) == 0.5
    finally:
        trainer.close()
    resumed = Trainer(config(2, 0.25), tmp_path, resume=True, tensorboard=False)  # annealed by hand
    try:
        assert resumed.config.styles.pass_start_share == 0.25 and share_of(resumed) == 0.25
    finally:
        resumed.close()
    with pytest.raises(ValueError, match="grf-single-player has no pass style; leave it at 0"):
        TrainConfig.for_scenario("grf-single-player", **{"styles.pass_start_share": 0.5})
    with pytest.raises(ValueError, match="pass_start_share must lie in"):
        TrainConfig.for_scenario("grf-two-player", **{"styles.pass_start_share": 2.0})


def test_the_traffic_curriculum_is_refused_where_there_is_no_traffic():
    from marl.config import TrainConfig

    with pytest.raises(ValueError, match="grf-single-player has no setting for; leave them at 0 and false"):
        TrainConfig.for_scenario("grf-single-player", **{"styles.traffic_vehicles": 10})
    with pytest.raises(ValueError, match="traffic_vehicles must be 0"):
        TrainConfig.for_scenario("highway", **{"styles.traffic_vehicles": -1})


def test_the_training_logs_style_effects_leave_out_episodes_from_curriculum_starts(tmp_path):
    from envs.styles import GRF_SINGLE_PLAYER
    from marl.adapters import EpisodeSummary
    from marl.collector import Chunk
    from marl.config import TrainConfig
    from marl.ppo import LossStats
    from marl.trainer import Trainer

    config = TrainConfig.for_scenario("grf-single-player", updates=1, env_version=1,
                                      **{"rollout.num_workers": 0, "rollout.envs_per_worker": 1,
                                         "network.hidden": 8, "network.style_hidden": 4})
    trainer = Trainer(config, tmp_path, tensorboard=False)
    try:
        spec = GRF_SINGLE_PLAYER

        def episode(shot: float, pa_shots: float, curriculum: bool) -> tuple[str, EpisodeSummary]:
            style = spec.to_vector({"shot_penalty_area": shot}, fill_neutral=True)
            return "self", EpisodeSummary(mode="agents", steps=400, style={"team_0": style},
                                          term_returns={"team_0": {"goal": 0.0}},
                                          metrics={"team_0": {"penalty_area_shots": pa_shots}},
                                          curriculum_start=curriculum)

        chunk = Chunk(batch=None, episodes=[episode(1.0, 1.0, False), episode(1.0, 0.0, False),
                                            episode(0.0, 0.0, False), episode(1.0, 3.0, True)])
        log = trainer._summarise([chunk], LossStats(0, 0, 0, 0, 0, 0, 0), 0, 0.0, 1.0)
    finally:
        trainer.close()
    # Paper's starts only: (1 + 0) / 2 - 0; with the curriculum episode it would be (1 + 0 + 3) / 3 - 0.
    assert log.style_metrics["penalty_area_shots|shot_penalty_area_high_minus_low"] == pytest.approx(0.5)
    assert log.metrics["penalty_area_shots"] == pytest.approx(1.0)  # the episode means keep every episode
