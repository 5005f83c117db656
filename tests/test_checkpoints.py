"""Damaged checkpoints: a clear sentence for a file that cannot be read, and a resume that falls back a checkpoint."""

from __future__ import annotations

import pytest

from lcmsp.cli import main
from marl.checkpoint import CheckpointError, load_inference_policy
from marl.config import TrainConfig
from marl.trainer import Trainer

SMALL = {"rollout.batch_size": 64, "rollout.trajectory_length": 16, "rollout.num_workers": 0,
         "network.hidden": 16, "network.style_hidden": 8, "checkpoint_every": 1}


def _train(run_dir, updates: int, resume: bool = False) -> Trainer:
    config = TrainConfig.for_scenario("grf-single-player", **SMALL, updates=updates)
    trainer = Trainer(config, run_dir, resume=resume, tensorboard=False)
    try:
        trainer.run(progress=False)
    finally:
        trainer.close()
    return trainer


def _truncate(path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # what an interrupted copy leaves


def test_training_keeps_the_previous_checkpoint_and_resume_falls_back_to_it(tmp_path):
    _train(tmp_path, updates=2)
    newest, previous = tmp_path / "checkpoint.pt", tmp_path / "checkpoint.prev.pt"
    assert newest.exists() and previous.exists()
    _truncate(newest)
    config = TrainConfig.for_scenario("grf-single-player", **SMALL, updates=3)
    with pytest.warns(UserWarning, match=r"checkpoint\.pt cannot be read .*resuming from checkpoint\.prev\.pt "
                                         r"\(update 1\)"):
        trainer = Trainer(config, tmp_path, resume=True, tensorboard=False)
    try:
        assert trainer.update == 1  # the state of the previous checkpoint, not a fresh run
        assert (tmp_path / "checkpoint.damaged.pt").exists() and not newest.exists()
        trainer.run(progress=False)
    finally:
        trainer.close()
    assert trainer.update == 3
    # the good update-1 checkpoint was not replaced by the damaged file: the run can fall back again
    resumed = Trainer(TrainConfig.for_scenario("grf-single-player", **SMALL, updates=3), tmp_path, resume=True,
                      tensorboard=False)
    assert resumed.update == 3
    resumed.close()


def test_resume_without_a_readable_checkpoint_is_one_sentence(tmp_path, capsys):
    _train(tmp_path, updates=1)  # one save: no previous checkpoint yet
    assert not (tmp_path / "checkpoint.prev.pt").exists()
    _truncate(tmp_path / "checkpoint.pt")
    code = main(["train", "--scenario", "grf-single-player", "--run-dir", str(tmp_path), "--resume", "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"{tmp_path / 'checkpoint.pt'} cannot be read" in err
    assert "start afresh without --resume" in err


def test_a_file_that_is_not_a_checkpoint_is_named_with_what_to_do(tmp_path, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text("12 not a checkpoint\n")
    with pytest.raises(CheckpointError, match=f"{notes} is damaged or not an lcmsp checkpoint .*give a policy.pt"):
        load_inference_policy(notes)
    code = main(["evaluate", "indicators", "--scenario", "highway", "--policy", str(notes), "--params", "speed",
                 "--out", str(tmp_path / "report")])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(notes) in err and "written by lcmsp train" in err
    assert "invalid literal" not in err
