"""Checkpoints, written atomically, and the small inference policy loaded from them.

A training checkpoint (``checkpoint.pt``) holds everything a resumed run
needs: the config, network and optimizer states, the RNG states, the opponent
pool and the counters. ``policy.pt`` holds only what acting needs (network
weights and dimensions, scenario, style-spec version, and how the policy is
played: ``acting``, :data:`ACTING`, and the sampling ``temperature``): it is the file
to ship.
Both are written to a temporary file in the same folder and renamed over the
old one, so a crash mid-write leaves the previous file intact. Training keeps
the checkpoint before the newest as ``checkpoint.prev.pt``; a resume whose
newest checkpoint is unreadable (a truncated copy) warns and continues from
it (:func:`load_resume_checkpoint`). A file that cannot be read is a
:class:`CheckpointError` naming the file and what to do.
"""

from __future__ import annotations

import math
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any, Mapping

import torch

from envs.styles import get_spec
from marl.config import NetworkConfig
from marl.networks import StyleActorCritic
from marl.observations import observation_arrays

CHECKPOINT = "checkpoint.pt"
PREVIOUS_CHECKPOINT = "checkpoint.prev.pt"
DAMAGED_CHECKPOINT = "checkpoint.damaged.pt"
POLICY = "policy.pt"
FORMAT_VERSION = 1
ACTING = ("sample", "greedy")
"""How a policy acts when the caller does not say: ``sample`` draws from its action distribution (what PPO trains),
``greedy`` takes its most likely action (a copy of a scripted teacher, which plays well only so). A policy file
without the key samples."""


class CheckpointError(ValueError):
    """A checkpoint or policy file that cannot be used; the message names it and says what to do."""


def atomic_save(obj: Any, path: Path, keep_previous: Path | None = None) -> None:
    """Write ``obj`` to ``path`` through a temporary file; the old ``path`` becomes ``keep_previous`` if given."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as file:
            torch.save(obj, file)
            file.flush()
            os.fsync(file.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp's 0600 would make shipped checkpoints private
        if keep_previous is not None and path.exists():
            os.replace(path, keep_previous)
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise


def network_meta(net: StyleActorCritic, scenario: str, network: NetworkConfig, state_dim: int | None,
                 env_version: int = 0) -> dict:
    """What rebuilding and using the network needs; ``value_terms`` is None for a scalar critic."""
    return {"obs_dim": net.obs_dim, "style_dim": net.style_dim, "n_actions": net.n_actions, "n_ids": net.n_ids,
            "state_dim": state_dim, "network": vars(network).copy(), "scenario": scenario,
            "spec_version": get_spec(scenario).version, "env_version": int(env_version),
            "value_terms": None if net.value_terms is None else list(net.value_terms)}


def build_network(meta: Mapping[str, Any]) -> StyleActorCritic:
    """The network ``meta`` describes; checkpoints written before per-term critics have a scalar one."""
    terms = meta.get("value_terms")
    return StyleActorCritic(meta["obs_dim"], meta["style_dim"], meta["n_actions"], meta["n_ids"], meta["state_dim"],
                            NetworkConfig(**meta["network"]), None if terms is None else tuple(terms))


_FIRST_LAYER = "obs_encoder.0.weight"
"""The actor's first layer, whose inputs are the observation and then the agent's id."""
# The tensors of a per-term critic that hold one entry per reward term (rows; value_moments: columns).
_PER_TERM = ("value_head.{last}.weight", "value_head.{last}.bias", "value_loc", "value_scale", "value_moments")


def warm_start(net: StyleActorCritic, source: str | Path, scenario: str) -> dict[str, list[str]]:
    """Copy the weights of another run's network (``source``: a run folder, checkpoint.pt or policy.pt) into ``net``.

    The source must be of the same scenario, style spec and network shape; its env version may differ. A
    per-term critic's entries are matched by term name, so a new env version that adds, drops or reorders
    terms keeps every value it shares with the old one; the others keep ``net``'s own initial values. A
    version whose observation appends values to the source's (the football episode memory) may take it too:
    the new inputs get zero weights, so the network acts as the source did until training uses them.
    Returns the term names ``{"copied": [...], "fresh": [...]}`` (both empty for a scalar critic).
    """
    data = load_file(source)
    meta = data["meta"]
    if meta["scenario"] != scenario:
        raise CheckpointError(f"init_from: {source} holds a {meta['scenario']} policy, not {scenario}; "
                              "give a run of the same scenario")
    if meta["spec_version"] != get_spec(scenario).version:
        raise CheckpointError(f"init_from: {source} was trained on style spec version {meta['spec_version']} of "
                              f"{scenario}, this install has version {get_spec(scenario).version}")
    wanted = {"obs_dim": net.obs_dim, "style_dim": net.style_dim, "n_actions": net.n_actions, "n_ids": net.n_ids,
              "network": vars(net.config)}
    # A policy saved before a network setting existed was built with its default.
    saved = {**meta, "network": {**vars(type(net.config)()), **meta["network"]}}
    appended = net.obs_dim - saved["obs_dim"]  # observation values the new version adds at its end
    if appended > 0:
        wanted["obs_dim"] = saved["obs_dim"]
    differ = [f"{name} {saved[name]!r} (this run: {value!r})" for name, value in wanted.items() if saved[name] != value]
    if (meta["value_terms"] is None) != (net.value_terms is None):
        differ.append("a per-term critic on one side and a scalar one on the other")
    if differ:
        raise CheckpointError(f"init_from: {source} has another network shape: {'; '.join(differ)}. "
                              "Give a run with the same network settings, or train from random weights")
    weights = dict(data["weights"] if "weights" in data else data["network"])
    own = net.state_dict()
    if appended > 0 and _FIRST_LAYER in weights:
        old = weights[_FIRST_LAYER]  # (hidden, obs_dim + n_ids) of the source
        grown = old.new_zeros((old.shape[0], old.shape[1] + appended))
        grown[:, :saved["obs_dim"]] = old[:, :saved["obs_dim"]]
        grown[:, saved["obs_dim"] + appended:] = old[:, saved["obs_dim"]:]  # the agent ids follow the observation
        weights[_FIRST_LAYER] = grown
    # A per-term critic's value rows and statistics follow the term names; every other tensor is copied whole.
    per_term = set() if net.value_terms is None else {
        name.format(last=len(net.value_head) - 1) for name in _PER_TERM}
    mismatched = [f"{name} {tuple(tensor.shape)} (this run: {tuple(own[name].shape)})"
                  for name, tensor in weights.items() if name in own and name not in per_term
                  and own[name].shape != tensor.shape]
    if mismatched or set(weights) != set(own):
        detail = "; ".join(mismatched) or f"parameters {sorted(set(weights) ^ set(own))}"
        raise CheckpointError(f"init_from: {source} has another network shape: {detail}. "
                              "Give a run with the same network settings, or train from random weights")
    terms = net.value_terms or ()
    source_row = {term: row for row, term in enumerate(meta["value_terms"] or ())}
    rows = [(row, source_row[term]) for row, term in enumerate(terms) if term in source_row]
    for name, tensor in weights.items():
        if name not in per_term:
            own[name] = tensor
        elif name == "value_moments":  # (3, n_values): one column per term
            for row, old in rows:
                own[name][:, row] = tensor[:, old]
        else:
            for row, old in rows:
                own[name][row] = tensor[old]
    net.load_state_dict(own)
    return {"copied": [t for t in terms if t in source_row], "fresh": [t for t in terms if t not in source_row]}


def save_policy(path: Path, net: StyleActorCritic, meta: dict, extra: dict | None = None) -> None:
    atomic_save({"format": FORMAT_VERSION, "meta": meta, "weights": net.state_dict(), **(extra or {})}, path)


def policy_file(path: str | Path) -> Path:
    """``path``, or in a run folder its ``policy.pt`` (else its ``checkpoint.pt``)."""
    path = Path(path)
    if path.is_dir():
        return path / POLICY if (path / POLICY).exists() else path / CHECKPOINT
    return path


def load_file(path: str | Path) -> dict:
    """Read ``policy.pt`` or ``checkpoint.pt`` (or the one in a run folder)."""
    path = policy_file(path)
    if not path.exists():
        raise CheckpointError(f"no checkpoint at {path}; give a run folder or a policy.pt / checkpoint.pt file")
    data, reason = _read(path)
    if reason is not None:
        raise CheckpointError(f"{path} is damaged or not an lcmsp checkpoint ({reason}); give a policy.pt or "
                              f"checkpoint.pt written by lcmsp train, or copy the file again")
    return data


def _read(path: Path) -> tuple[dict | None, str | None]:
    """The checkpoint at ``path``, or why it cannot be used."""
    try:
        data = torch.load(path, map_location="cpu", weights_only=False)
    except FileNotFoundError:
        return None, "missing"
    except Exception as error:  # torch.load fails in many ways on a truncated or foreign file
        lines = str(error).strip().splitlines()
        return None, f"{type(error).__name__}: {lines[0]}" if lines else type(error).__name__
    if not isinstance(data, dict) or data.get("format") != FORMAT_VERSION:
        return None, f"not a checkpoint of format {FORMAT_VERSION}"
    return data, None


def load_resume_checkpoint(run_dir: str | Path) -> dict:
    """The newest readable training checkpoint of a run: ``checkpoint.pt``, else ``checkpoint.prev.pt``.

    When the newest cannot be read it is renamed ``checkpoint.damaged.pt`` (so the next save does not
    rotate it over the good previous one) and a warning says which update the run goes back to.
    """
    run_dir = Path(run_dir)
    newest, previous = run_dir / CHECKPOINT, run_dir / PREVIOUS_CHECKPOINT
    if not newest.exists() and not previous.exists():
        raise CheckpointError(f"--resume: no {CHECKPOINT} in {run_dir}; start without --resume")
    saved, reason = _read(newest)
    if reason is None:
        return saved
    if not previous.exists():
        raise CheckpointError(f"--resume: {newest} cannot be read ({reason}) and there is no {PREVIOUS_CHECKPOINT} "
                              f"beside it; start afresh without --resume or in a new --run-dir")
    saved, previous_reason = _read(previous)
    if previous_reason is not None:
        raise CheckpointError(f"--resume: neither {newest} ({reason}) nor {previous} ({previous_reason}) can be "
                              f"read; start afresh without --resume or in a new --run-dir")
    if newest.exists():
        os.replace(newest, run_dir / DAMAGED_CHECKPOINT)
    warnings.warn(f"{newest} cannot be read ({reason}); resuming from {PREVIOUS_CHECKPOINT} (update "
                  f"{saved['update']}) and keeping the unreadable file as {DAMAGED_CHECKPOINT}", stacklevel=2)
    return saved


def check_acting(acting: str, source: str | Path = "the policy") -> str:
    """``acting`` if it is one of :data:`ACTING`, else a :class:`CheckpointError` naming ``source``."""
    if acting not in ACTING:
        raise CheckpointError(f"{source}: acting must be one of {', '.join(ACTING)}, got {acting!r}")
    return acting


def check_temperature(temperature: Any, source: str | Path = "the policy") -> float:
    """``temperature`` as a float if it is a positive finite number, else a :class:`CheckpointError` naming
    ``source``."""
    try:
        value = float(temperature)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise CheckpointError(f"{source}: the sampling temperature must be a positive number (1 samples the policy "
                              f"as trained), got {temperature!r}")
    return value


def set_acting(path: str | Path, acting: str | None = None, temperature: float | None = None) -> Path:
    """Rewrite the policy file at ``path`` (or a run folder's) to act ``acting`` by default and to sample at
    ``temperature`` (None: unchanged); weights unchanged."""
    path = policy_file(path)
    meta = {}
    if acting is not None:
        meta["acting"] = check_acting(acting, path)
    if temperature is not None:
        meta["temperature"] = check_temperature(temperature, path)
    data = load_file(path)
    data["meta"] = {**data["meta"], **meta}
    atomic_save(data, path)
    return path


class InferencePolicy:
    """A trained network acting for the agents of one env (see ``marl.policy.Policy``).

    ``acting`` is how it acts when :meth:`act` is not told (``deterministic=None``): the policy file's own
    setting (:data:`ACTING`). ``temperature`` divides the logits whenever it samples (the file's ``temperature``,
    1 when it has none)."""

    def __init__(self, net: StyleActorCritic, scenario: str, seed: int | None = None, env_version: int = 0,
                 acting: str = "sample", temperature: float = 1.0) -> None:
        self.net = net.eval()
        self.scenario = scenario
        self.env_version = int(env_version)
        """The version of the scenario's env the policy was trained on (its observations)."""
        self.acting = check_acting(acting)
        self.temperature = check_temperature(temperature)
        self._style_dim = net.style_dim
        self._generator = torch.Generator().manual_seed(0 if seed is None else seed)

    def act(self, observations: Mapping[str, Any], *, deterministic: bool | None = None) -> dict[str, int]:
        if not observations:
            return {}
        if deterministic is None:
            deterministic = self.acting == "greedy"
        agents, obs, style, mask, ids = observation_arrays(observations, self._style_dim, self.net.n_actions)
        state = None
        if self.net.centralized:  # acting needs only the actor; the critic's input is left at zero
            state = torch.zeros((len(agents), self.net.state_encoder[0].in_features - self.net.n_ids))
        actions, _, _ = self.net.act(torch.as_tensor(obs), torch.as_tensor(style), torch.as_tensor(mask),
                                     torch.as_tensor(ids), state, generator=self._generator,
                                     deterministic=deterministic, temperature=self.temperature)
        return dict(zip(agents, actions.tolist()))


def load_inference_policy(path: str | Path, scenario: str | None = None) -> InferencePolicy:
    """Load ``policy.pt`` or ``checkpoint.pt`` (or a run folder) for acting."""
    data = load_file(path)
    meta = data["meta"]
    if scenario is not None and meta["scenario"] != scenario:
        raise ValueError(f"{path} holds a {meta['scenario']} policy, not {scenario}")
    if meta["spec_version"] != get_spec(meta["scenario"]).version:
        raise ValueError(f"{path} was trained on style spec version {meta['spec_version']} of {meta['scenario']}, "
                         f"but this install has version {get_spec(meta['scenario']).version}; retrain it")
    net = build_network(meta)
    net.load_state_dict(data["weights"] if "weights" in data else data["network"])
    return InferencePolicy(net, meta["scenario"], env_version=int(meta.get("env_version", 0)),
                           acting=check_acting(meta.get("acting", "sample"), path),
                           temperature=check_temperature(meta.get("temperature", 1.0), path))
