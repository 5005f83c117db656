"""The trainer and collector on real envs: resume, worker recovery, checkpoints, the CLI."""

from __future__ import annotations

import json
import os
import signal
import warnings

import pytest
import torch

from lcmsp.cli import main
from marl.checkpoint import load_inference_policy
from marl.config import TrainConfig
from marl.networks import StyleActorCritic
from marl.config import NetworkConfig
from marl.collector import Collector
from marl.trainer import Trainer

SMALL = {"rollout.batch_size": 128, "rollout.trajectory_length": 32, "network.hidden": 32, "network.style_hidden": 16,
         "rollout.restart_at_checkpoint": True}


def _train(run_dir, updates, resume=False, workers=0, scenario="grf-single-player"):
    config = TrainConfig.for_scenario(scenario, **SMALL, **{"updates": updates, "checkpoint_every": 2,
                                                             "rollout.num_workers": workers})
    trainer = Trainer(config, run_dir, resume=resume, tensorboard=False)
    try:
        history = trainer.run(progress=False)
    finally:
        trainer.close()
    return trainer, history


def test_resumed_run_equals_uninterrupted_run(tmp_path):
    whole, whole_history = _train(tmp_path / "whole", updates=4)
    _train(tmp_path / "split", updates=2)
    resumed, resumed_history = _train(tmp_path / "split", updates=4, resume=True)
    assert resumed.update == whole.update == 4
    assert resumed.env_steps == whole.env_steps
    for name, tensor in whole.net.state_dict().items():
        assert torch.equal(tensor, resumed.net.state_dict()[name]), name
    assert [vars(h.loss) for h in resumed_history] == [vars(h.loss) for h in whole_history[2:]]
    # The optimizer's moments and the RNGs came back too, so the next update would be identical as well.
    _assert_same_state(whole, resumed)


def _assert_same_state(a: Trainer, b: Trainer) -> None:
    """Everything the next update depends on: weights, Adam's moments and step counts, every RNG, the pool."""
    for name, tensor in a.net.state_dict().items():
        assert torch.equal(tensor, b.net.state_dict()[name]), name
    state_a, state_b = a.optimizer.state_dict()["state"], b.optimizer.state_dict()["state"]
    assert state_a.keys() == state_b.keys() and state_a
    for index in state_a:
        for key, value in state_a[index].items():
            assert torch.equal(torch.as_tensor(value), torch.as_tensor(state_b[index][key])), (index, key)
    assert torch.equal(a.generator.get_state(), b.generator.get_state())
    assert a.rng.bit_generator.state == b.rng.bit_generator.state
    assert list(a.pool.snapshots) == list(b.pool.snapshots)
    for name, weights in a.pool.snapshots.items():
        assert all(torch.equal(weights[k], b.pool.snapshots[name][k]) for k in weights), name
    assert {n: vars(r) for n, r in a.pool.records.items()} == {n: vars(r) for n, r in b.pool.records.items()}
    assert a.pool.learner_rating == b.pool.learner_rating
    assert (a.update, a.env_steps) == (b.update, b.env_steps)


def test_resume_refuses_a_changed_setting_with_a_sentence_naming_it(tmp_path, capsys):
    _train(tmp_path, updates=1)
    changed = TrainConfig.for_scenario("grf-single-player", **SMALL, **{
        "updates": 3, "checkpoint_every": 2, "rollout.num_workers": 0, "ppo.learning_rate": 1e-4})
    with pytest.raises(ValueError, match=r"ppo\.learning_rate was 5e-05, now 0\.0001.*only updates, log_every"):
        Trainer(changed, tmp_path, resume=True, tensorboard=False)
    # How far to go, how often to log and how the advantage weighs the terms may change; they are applied,
    # recorded in config.json, and a change to what the run computes is named on stderr.
    allowed = TrainConfig.for_scenario("grf-single-player", **SMALL, **{
        "updates": 3, "checkpoint_every": 2, "rollout.num_workers": 0, "log_every": 5,
        "critic.advantage_norm": "power"})
    trainer = Trainer(allowed, tmp_path, resume=True, tensorboard=False)
    trainer.close()
    assert (trainer.config.updates, trainer.config.log_every, trainer.update) == (3, 5, 1)
    assert trainer.config.critic.advantage_norm == "power"
    assert json.loads((tmp_path / "config.json").read_text())["log_every"] == 5
    assert "--resume: critic.advantage_norm was 'sum', now 'power'" in capsys.readouterr().err
    # The CLI: options left out come from the checkpoint; a changed one is refused with the same sentence.
    base = ["train", "--scenario", "grf-single-player", "--run-dir", str(tmp_path), "--no-progress", "--resume"]
    assert main(base + ["--updates", "1", "--rollout.batch_size", "128"]) == 0
    assert main(base + ["--updates", "1", "--rollout.batch_size", "256"]) == 2
    assert "rollout.batch_size was 128, now 256" in capsys.readouterr().err


def test_a_resume_may_change_which_styles_new_episodes_draw(tmp_path, capsys):
    """The style-sampling shares are curricula: a resume may change them (the adaptive share then starts its
    success record afresh), and the workers draw with the new shares."""
    _train(tmp_path, updates=1)
    changed = TrainConfig.for_scenario("grf-single-player", **SMALL, **{
        "updates": 2, "checkpoint_every": 2, "rollout.num_workers": 0,
        "styles.eval_share": 0.25, "styles.adaptive_share": 0.5})
    trainer = Trainer(changed, tmp_path, resume=True, tensorboard=False)
    try:
        assert trainer.lags is not None and trainer.update == 1
        group = trainer.collector.workers[0].group
        assert (group.eval_share, group.adaptive_share) == (0.25, 0.5)
        trainer.run(progress=False)
    finally:
        trainer.close()
    err = capsys.readouterr().err
    assert "--resume: styles.eval_share was 0.0, now 0.25" in err
    assert "--resume: styles.adaptive_share was 0.0, now 0.5" in err


def test_resume_needs_a_checkpoint(tmp_path):
    config = TrainConfig.for_scenario("grf-single-player", **SMALL)
    with pytest.raises(ValueError, match="no checkpoint.pt"):
        Trainer(config, tmp_path, resume=True, tensorboard=False)


def test_a_fresh_run_refuses_a_folder_holding_a_run(tmp_path):
    _train(tmp_path, updates=1)
    before = (tmp_path / "checkpoint.pt").read_bytes()
    config = TrainConfig.for_scenario("grf-single-player", **SMALL)
    with pytest.raises(ValueError, match="already holds a run .*--resume"):
        Trainer(config, tmp_path, tensorboard=False)
    assert (tmp_path / "checkpoint.pt").read_bytes() == before


def test_worker_processes_give_the_same_experience_as_in_process_envs(tmp_path):
    local, _ = _train(tmp_path / "local", updates=1, workers=0)
    # Two workers with one env each are two envs: compare against two in-process envs... of one worker.
    config = TrainConfig.for_scenario("grf-single-player", **SMALL, **{"updates": 1, "rollout.num_workers": 1})
    trainer = Trainer(config, tmp_path / "proc", tensorboard=False)
    try:
        trainer.run(progress=False)
    finally:
        trainer.close()
    for name, tensor in local.net.state_dict().items():
        assert torch.equal(tensor, trainer.net.state_dict()[name]), name


def test_an_update_logs_how_long_the_workers_were_busy_while_it_collected(tmp_path):
    trainer, history = _train(tmp_path / "run", updates=1, workers=1)
    log = history[0]
    assert 0.0 < log.collect_seconds + log.learn_seconds <= log.seconds
    assert 0.0 < log.worker_busy <= 1.0  # one worker: it waited only for the hand-off
    record = json.loads((tmp_path / "run" / "progress.jsonl").read_text().splitlines()[0])
    assert record["collect_seconds"] == log.collect_seconds and record["worker_busy"] == log.worker_busy
    assert log.dropped_envs == record["dropped_envs"] == 0  # no worker failed


def _collector(timeout=60.0):
    return Collector("grf-single-player", num_workers=2, envs_per_worker=1, seed=0, step_timeout_s=timeout)


def _net(c):
    torch.manual_seed(0)
    return StyleActorCritic(c.obs_dim, c.style_dim, c.n_actions, c.n_ids, c.state_dim,
                            NetworkConfig(hidden=16, style_hidden=8))


@pytest.mark.parametrize("failure", ["killed", "hung"])
def test_a_failed_worker_is_restarted_and_its_partial_trajectory_dropped(failure):
    collector = _collector(timeout=0.5)
    try:
        net = _net(collector)
        collector.start(0, ["self", "self"], ["self", "self"])
        healthy = collector.collect(net, 16, 0.99, 0.95, 0, {}, lambda: "self")
        assert healthy.dropped == 0 and healthy.agent_steps == 32
        victim = collector.workers[1].pid
        os.kill(victim, signal.SIGKILL if failure == "killed" else signal.SIGSTOP)
        with pytest.warns(RuntimeWarning, match="restarting"):
            broken = collector.collect(net, 16, 0.99, 0.95, 0, {}, lambda: "self")
        assert broken.dropped == 1 and broken.agent_steps == 16  # only the healthy env's transitions
        assert collector.workers[1].pid != victim
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            after = collector.collect(net, 16, 0.99, 0.95, 0, {}, lambda: "self")
        assert after.dropped == 0 and after.agent_steps == 32
    finally:
        if failure == "hung":
            try:
                os.kill(victim, signal.SIGKILL)
            except ProcessLookupError:
                pass
        collector.close()


@pytest.mark.parametrize("restart, in_flight, lags", [
    (True, [True, False, True, False, False], [0, 1, 0, 1, 0]),  # not across the boundaries after updates 2 and 4
    (False, [True, True, True, True, False], [0, 1, 1, 1, 1]),
])
def test_overlapped_collection_steps_the_next_chunk_while_the_learner_updates(tmp_path, monkeypatch, restart,
                                                                              in_flight, lags):
    """rollout.overlap: the next update's chunk is in the worker's hands during each PPO update but the last
    (and those before a restart boundary), so every other batch was acted by the weights one update old."""
    import marl.trainer as trainer_module

    seen = []
    update = trainer_module.ppo_update

    def recording_update(*args, **kwargs):
        seen.append(trainer.collector.in_flight)
        return update(*args, **kwargs)

    monkeypatch.setattr(trainer_module, "ppo_update", recording_update)
    config = TrainConfig.for_scenario("grf-single-player", **{
        **SMALL, "rollout.restart_at_checkpoint": restart, "updates": 5, "checkpoint_every": 2,
        "rollout.num_workers": 1, "rollout.trajectory_length": 64, "rollout.overlap": True})  # one chunk a batch
    trainer = Trainer(config, tmp_path, tensorboard=False)
    try:
        history = trainer.run(progress=False)
    finally:
        trainer.close()
    assert seen == in_flight
    assert [h.behaviour_lag for h in history] == lags
    assert all(h.agent_steps >= 128 for h in history) and trainer.env_steps == 5 * 128


def test_a_collector_closed_with_a_chunk_in_flight_stops_its_workers():
    collector = _collector()
    processes = [worker.process for worker in collector.workers]
    try:
        net = _net(collector)
        collector.start(0, ["self", "self"], ["self", "self"])
        collector.dispatch(net, 2000, 0.99, 0.95, 0, {}, lambda: "self")
        with pytest.raises(RuntimeError, match="already in flight"):
            collector.dispatch(net, 16, 0.99, 0.95, 0, {}, lambda: "self")
        with pytest.raises(RuntimeError, match="in flight"):
            collector.start(0, ["self", "self"], ["self", "self"])
    finally:
        collector.close()
    assert not any(process.is_alive() for process in processes)


def test_cli_trains_writes_a_loadable_policy_and_resumes(tmp_path):
    run_dir = tmp_path / "run"
    args = ["train", "--scenario", "grf-two-player", "--run-dir", str(run_dir), "--no-progress", "--updates", "1",
            "--rollout.num_workers", "0", "--rollout.batch_size", "64", "--rollout.trajectory_length", "16",
            "--network.hidden", "32"]
    assert main(args) == 0
    assert (run_dir / "checkpoint.pt").exists() and (run_dir / "policy.pt").exists()
    assert main(args[:-8] + ["--updates", "2", "--resume"]) == 0
    policy = load_inference_policy(run_dir, "grf-two-player")
    from envs.football import grf_two_player_v0

    env = grf_two_player_v0.parallel_env()
    obs, _ = env.reset(seed=0)
    actions = policy.act(obs)
    assert set(actions) == set(env.agents)
    assert all(obs[a]["action_mask"][actions[a]] for a in actions)
    env.close()
    with pytest.raises(ValueError, match="grf-two-player policy"):
        load_inference_policy(run_dir, "grf-5v5")
    assert main(["train", "--scenario", "grf-two-player", "--ppo.gamma", "high"]) == 2


def test_5v5_self_play_uses_snapshots_and_the_builtin_ai_and_survives_eviction(tmp_path):
    config = TrainConfig.for_scenario("grf-5v5", **{
        "updates": 4, "checkpoint_every": 2, "rollout.num_workers": 0, "rollout.envs_per_worker": 2,
        "rollout.batch_size": 64, "rollout.trajectory_length": 16, "network.hidden": 32, "network.style_hidden": 16,
        "selfplay.latest_prob": 0.0, "selfplay.builtin_prob": 0.5, "selfplay.snapshot_every": 1,
        "selfplay.pool_size": 1, "rollout.restart_at_checkpoint": True,
    })
    trainer = Trainer(config, tmp_path, tensorboard=False)
    try:
        trainer.run(progress=False)
        opponents = set(trainer.collector.opponents) | set(trainer.collector.pending)
    finally:
        trainer.close()
    assert list(trainer.pool.snapshots) == ["snapshot_000004"]  # older ones were evicted
    # The episodes started at update 2 still play the snapshot of update 2, evicted since.
    assert "snapshot_000002" in opponents
    assert any(name.startswith("builtin") for name in opponents)
    assert all(h.agent_steps > 0 for h in trainer.history)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_background_run_stops_on_a_signal_with_a_checkpoint(tmp_path, signum):
    """`kill` (or `kill -INT`, which a shell's background jobs would otherwise ignore) saves and stops."""
    import json
    import subprocess
    import sys
    import time

    run_dir = tmp_path / "run"
    command = [sys.executable, "-m", "lcmsp.cli", "train", "--scenario", "grf-single-player", "--run-dir", str(run_dir),
               "--updates", "1000", "--no-progress", "--rollout.num_workers", "0",
               *[f"--{key}={value}" for key, value in SMALL.items()]]
    # Started the way a shell starts `cmd &`: SIGINT ignored in the child.
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    progress = run_dir / "progress.jsonl"
    deadline = time.monotonic() + 120
    try:
        while not (progress.exists() and progress.read_text().count("\n") >= 1):
            assert process.poll() is None and time.monotonic() < deadline, process.stdout.read() if process.poll() else "slow"
            time.sleep(0.2)
        process.send_signal(signum)
        output, _ = process.communicate(timeout=60)
    finally:  # a failed wait must not leave a training running in the background
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 130, output
    assert "checkpoint of update" in output
    saved = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    assert saved["update"] >= 1 and saved["update"] == json.loads(progress.read_text().splitlines()[-1])["update"]


FIVE_SMALL = {
    "checkpoint_every": 2, "rollout.num_workers": 0, "rollout.envs_per_worker": 2, "rollout.batch_size": 64,
    "rollout.trajectory_length": 16, "network.hidden": 32, "network.style_hidden": 16, "selfplay.latest_prob": 0.3,
    "selfplay.builtin_prob": 0.3, "selfplay.snapshot_every": 1, "selfplay.pool_size": 2,
    "rollout.restart_at_checkpoint": True,
}


@pytest.fixture
def short_5v5_matches(monkeypatch):
    """5v5 matches of 24 steps instead of 3,000, so that a few tiny updates finish episodes and rate opponents."""
    import dataclasses

    from envs.football.scenarios import FIVE_V_FIVE, episode_plan

    monkeypatch.setattr(episode_plan(FIVE_V_FIVE), "scenario", dataclasses.replace(FIVE_V_FIVE, game_duration=24))


@pytest.mark.parametrize("overlap", [False, True])
def test_5v5_resumed_from_a_sigint_checkpoint_equals_the_uninterrupted_run(tmp_path, short_5v5_matches, overlap):
    """Self-play with its pool: a real SIGINT during update 3 keeps update 2's checkpoint, and the resumed run ends where the whole one does.

    With overlapped collection too: it never runs ahead across a restart boundary.
    """
    whole, _ = _train_5v5(tmp_path / "whole", updates=4, overlap=overlap)
    # The pool, its snapshots and the finished games against them are part of the state.
    assert len(whole.pool.snapshots) == 2 and sum(r.games for r in whole.pool.records.values()) >= 4

    config = TrainConfig.for_scenario("grf-5v5", **FIVE_SMALL, updates=4, **{"rollout.overlap": overlap})
    trainer = Trainer(config, tmp_path / "split", tensorboard=False)
    dispatch = trainer.collector.dispatch

    def interrupted_dispatch(*args, **kwargs):
        if trainer.update == 2:  # update 3 is being collected: the user presses Ctrl-C
            signal.raise_signal(signal.SIGINT)
        return dispatch(*args, **kwargs)

    trainer.collector.dispatch = interrupted_dispatch
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            trainer.run(progress=False)
    finally:
        signal.signal(signal.SIGINT, previous)
        trainer.close()
    assert torch.load(tmp_path / "split" / "checkpoint.pt", weights_only=False)["update"] == 2
    resumed, _ = _train_5v5(tmp_path / "split", updates=4, resume=True, overlap=overlap)
    _assert_same_state(whole, resumed)


def test_a_resume_may_change_the_opponent_mix_of_new_matches(tmp_path, short_5v5_matches, capsys):
    """The opponent mix is a curriculum (issue 17: the built-in AI at 0.05, then harder): a resume may change
    which opponents new matches draw, and every match started after it draws from the new mix. The pool's size
    stays, as a smaller one would drop snapshots."""
    first, _ = _train_5v5(tmp_path, updates=2)
    before = {name: record.games for name, record in first.pool.records.items()}
    mix = {"selfplay.latest_prob": 0.0, "selfplay.builtin_prob": 1.0, "selfplay.builtin_difficulties": (0.05,)}
    config = TrainConfig.for_scenario("grf-5v5", **{**FIVE_SMALL, **mix}, updates=4)
    trainer = Trainer(config, tmp_path, resume=True, tensorboard=False)
    try:
        trainer.run(progress=False)
    finally:
        trainer.close()
    after = {name: record.games for name, record in trainer.pool.records.items()}
    new_games = {name: games - before.get(name, 0) for name, games in after.items() if games > before.get(name, 0)}
    assert list(new_games) == ["builtin:0.05"] and new_games["builtin:0.05"] >= 2
    assert json.loads((tmp_path / "config.json").read_text())["selfplay"]["builtin_difficulties"] == [0.05]
    err = capsys.readouterr().err
    assert "--resume: selfplay.builtin_prob was 0.3, now 1.0" in err
    assert "--resume: selfplay.builtin_difficulties was (0.05, 1.0), now (0.05,)" in err
    smaller = TrainConfig.for_scenario("grf-5v5", **{**FIVE_SMALL, "selfplay.pool_size": 1}, updates=4)
    with pytest.raises(ValueError, match=r"selfplay\.pool_size was 2, now 1"):
        Trainer(smaller, tmp_path, resume=True, tensorboard=False)


def _train_5v5(run_dir, updates, resume=False, overlap=False):
    config = TrainConfig.for_scenario("grf-5v5", **FIVE_SMALL, updates=updates, **{"rollout.overlap": overlap})
    trainer = Trainer(config, run_dir, resume=resume, tensorboard=False)
    try:
        history = trainer.run(progress=False)
    finally:
        trainer.close()
    return trainer, history


def test_a_checkpoint_in_the_middle_of_a_5v5_match_leaves_the_match_running(tmp_path):
    """Without restart_at_checkpoint (the default), episodes run on across checkpoints; a resume starts fresh ones."""
    settings = {**FIVE_SMALL, "rollout.restart_at_checkpoint": False, "checkpoint_every": 1, "updates": 3}
    trainer = Trainer(TrainConfig.for_scenario("grf-5v5", **settings), tmp_path, tensorboard=False)
    try:
        trainer.run(progress=False)
        adapters = trainer.collector.workers[0].group.adapters
        # A 16-step chunk of 2 envs gives at least 2 x 4 x 16 = 128 >= 64 learner transitions: one chunk per update,
        # so 3 updates are 48 steps of one match (3,000 steps long), through 3 checkpoints.
        assert [adapter._steps for adapter in adapters] == [48, 48]
        assert torch.load(tmp_path / "checkpoint.pt", weights_only=False)["update"] == 3
    finally:
        trainer.close()
    resumed = Trainer(TrainConfig.for_scenario("grf-5v5", **{**settings, "updates": 4}), tmp_path, resume=True,
                      tensorboard=False)
    try:
        resumed.run(progress=False)
        assert [adapter._steps for adapter in resumed.collector.workers[0].group.adapters] == [16, 16]
    finally:
        resumed.close()

