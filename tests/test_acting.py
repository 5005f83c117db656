"""How a policy acts: its file says (``acting``: sample or greedy), a caller can overrule it, reports say which."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
import torch

from lcmsp.cli import main
from lcmsp.commands import add_acting_options
from marl.checkpoint import CheckpointError, load_file, load_inference_policy, network_meta, save_policy
from marl.config import NetworkConfig
from marl.networks import StyleActorCritic
from marl.policy import acting_of

OBS_DIM, STYLE_DIM, N_ACTIONS = 6, 3, 5


@pytest.fixture
def policy_file(tmp_path):
    """A small highway-shaped network whose logits are nearly flat: sampling it varies from call to call."""
    net = StyleActorCritic(OBS_DIM, STYLE_DIM, N_ACTIONS, 1, None, NetworkConfig(hidden=16, style_hidden=8))
    with torch.no_grad():
        last = net.policy_head[-1]
        last.weight.mul_(0.01)
        last.bias.copy_(torch.tensor([0.0, 0.0, 0.3, 0.0, 0.0]))  # action 2 the most likely, not by much
    meta = network_meta(net, "highway", NetworkConfig(hidden=16, style_hidden=8), None)
    meta.update(obs_dim=OBS_DIM, style_dim=STYLE_DIM)
    save_policy(tmp_path / "policy.pt", net, meta)
    return tmp_path / "policy.pt"


def _actions(policy, **kwargs) -> list[int]:
    observation = {"ego": np.linspace(-1.0, 1.0, OBS_DIM + STYLE_DIM, dtype=np.float32)}
    return [policy.act(observation, **kwargs)["ego"] for _ in range(60)]


def test_a_policy_acts_as_its_file_says_unless_the_caller_says_otherwise(policy_file, capsys):
    assert len(set(_actions(load_inference_policy(policy_file)))) > 1  # no key: it samples
    assert acting_of(str(policy_file)) == "sample"
    weights = load_file(policy_file)["weights"]

    assert main(["policy", str(policy_file.parent), "--acting", "greedy"]) == 0
    out = capsys.readouterr().out
    assert "now acts greedy by default" in out and "acting:       greedy" in out and "scenario:     highway" in out
    policy = load_inference_policy(policy_file)
    assert policy.acting == "greedy"
    assert set(_actions(policy)) == {2}  # its most likely action, every time
    assert len(set(_actions(policy, deterministic=False))) > 1  # --sample overrules the file
    assert acting_of(str(policy_file)) == "greedy" and acting_of(str(policy_file), False) == "sample"
    rewritten = load_file(policy_file)["weights"]
    assert all(torch.equal(weights[key], rewritten[key]) for key in weights)  # only the meta changed

    assert main(["policy", str(policy_file), "--acting", "sample"]) == 0
    assert len(set(_actions(load_inference_policy(policy_file)))) > 1
    assert acting_of("random") == "sample" and acting_of("teacher") == "scripted"


def test_an_unknown_acting_is_refused_with_the_known_ones(policy_file, capsys):
    with pytest.raises(SystemExit):
        main(["policy", str(policy_file), "--acting", "bold"])
    assert "invalid choice: 'bold'" in capsys.readouterr().err
    data = load_file(policy_file)
    data["meta"]["acting"] = "bold"  # a file written by hand
    torch.save(data, policy_file)
    with pytest.raises(CheckpointError, match=r"policy\.pt: acting must be one of sample, greedy, got 'bold'"):
        load_inference_policy(policy_file)
    assert main(["policy", str(policy_file.parent / "missing")]) == 2
    assert "no checkpoint at" in capsys.readouterr().err


def test_deterministic_and_sample_are_one_choice_and_neither_leaves_it_to_the_policy(capsys):
    parser = argparse.ArgumentParser()
    add_acting_options(parser)
    assert parser.parse_args([]).deterministic is None
    assert parser.parse_args(["--deterministic"]).deterministic is True
    assert parser.parse_args(["--sample"]).deterministic is False
    with pytest.raises(SystemExit):
        parser.parse_args(["--deterministic", "--sample"])
    assert "not allowed with argument" in capsys.readouterr().err


def test_the_report_header_says_how_the_episodes_acted(policy_file):
    from lcmsp.evaluation.episodes import RunConfig
    from lcmsp.evaluation.studies import StudyConfig

    def acting(policy: str, deterministic=None, episodes: int = 1) -> str | None:
        run = RunConfig(policy=policy, deterministic=deterministic)
        return StudyConfig(study="indicators", scenario="highway", run=run, episodes=episodes).to_json()["acting"]

    assert acting(str(policy_file)) == "sample (the policy's own)"
    main(["policy", str(policy_file), "--acting", "greedy"])
    assert acting(str(policy_file)) == "greedy (the policy's own)"
    assert acting(str(policy_file), False) == "sample" and acting(str(policy_file), True) == "greedy"
    assert acting("teacher") == "scripted" and acting("random") == "sample"
    assert acting(str(policy_file), episodes=0) is None  # a translation-only study plays nothing


def test_a_temperature_below_1_samples_the_likely_actions_more_and_is_refused_unless_positive(policy_file, capsys):
    assert len(set(_actions(load_inference_policy(policy_file)))) > 1
    assert main(["policy", str(policy_file), "--temperature", "0.01"]) == 0  # logits / 0.01: action 2 by 30
    assert "now acts sample by default, sampling at temperature 0.01" in capsys.readouterr().out
    policy = load_inference_policy(policy_file)
    assert policy.temperature == 0.01 and policy.acting == "sample"
    assert set(_actions(policy)) == {2}
    assert acting_of(str(policy_file)) == "sample at temperature 0.01"
    assert acting_of(str(policy_file), True) == "greedy"

    main(["policy", str(policy_file), "--acting", "greedy"])  # the temperature stays for when it is sampled
    assert acting_of(str(policy_file)) == "greedy" and acting_of(str(policy_file), False) == "sample at temperature 0.01"
    assert set(_actions(load_inference_policy(policy_file), deterministic=False)) == {2}

    for bad in ("0", "-1", "nan", "inf"):
        assert main(["policy", str(policy_file), "--temperature", bad]) == 2
        assert "the sampling temperature must be a positive number" in capsys.readouterr().err
    assert load_inference_policy(policy_file).temperature == 0.01  # a refused value leaves the file as it was
