"""Dual-clip PPO: GAE, the loss of a batch, and one update (paper appendix A.4, Eq. 4-5).

Nothing here touches an environment: a :class:`Batch` of tensors goes in, a
loss and typed statistics come out.

Policy loss, with ratio ``r = pi / pi_old`` and ``r_c = clip(r, 1 - eps, 1 + eps)``::

    L_clip = min(r A, r_c A)
    L      = -mean( L_clip                 if A >= 0
                    max(L_clip, c A)       if A <  0 )     # dual clip, c = 3

Value loss ``mean((V - G)^2)`` with ``G = V_old + A`` (Eq. 5); the total adds
``value_coef`` times it and subtracts ``entropy_coef`` times the entropy. With a
scripted teacher's actions in the batch (kickstarting, Schmitt et al. 2018), it
adds ``teacher_coef`` times the cross-entropy ``-mean(log pi(a_teacher | s))``,
optionally weighting each teacher action by its batch share to the power
``-teacher_balance`` (the rare brakes and escapes of a driver count more).

A per-term critic predicts one value per named reward term. GAE then runs per
term (each term is a reward stream of its own), the policy's advantage is the
sum of the terms' advantages, standardised after summing (``"sum"``) or each
term before (``"per_term"``), or each term divided by its batch spread raised
to a power ``p`` before summing and standardising (``"power"``: ``p = 0`` is
``"sum"``, ``p = 1`` weighs every term alike, ``p = 0.5`` compresses the range
of scales without lifting a near-silent term's noise to a full unit), and the
value loss sums the terms' squared errors. With one term every quantity is
the scalar critic's.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np
import torch

from marl.config import ADVANTAGE_NORMS, PPOConfig
from marl.networks import StyleActorCritic


def gae(rewards: np.ndarray, values: np.ndarray, dones: np.ndarray, last_values: np.ndarray,
        gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimation over a chunk of shape (T, N).

    ``dones[t]`` ends the episode after step ``t``: nothing flows back across it.
    An episode cut by a time limit is not a terminal state; the collector adds
    ``gamma * V(final observation)`` to its last reward before calling this, so
    here every done is treated alike. ``last_values`` are the values of the
    observations that follow the chunk. Returns advantages and returns
    (advantages + values).
    """
    steps = rewards.shape[0]
    advantages = np.zeros(rewards.shape, dtype=np.float64)
    running = np.zeros(rewards.shape[1:], dtype=np.float64)
    next_values = last_values.astype(np.float64)
    for t in reversed(range(steps)):
        alive = 1.0 - dones[t].astype(np.float64)
        delta = rewards[t] + gamma * next_values * alive - values[t]
        running = delta + gamma * lam * alive * running
        advantages[t] = running
        next_values = values[t]
    return advantages.astype(np.float32), (advantages + values).astype(np.float32)


@dataclass
class Batch:
    """Flat tensors of agent transitions; ``state`` is None without a centralized critic."""

    obs: torch.Tensor
    style: torch.Tensor
    mask: torch.Tensor
    agent_ids: torch.Tensor
    actions: torch.Tensor
    old_log_probs: torch.Tensor
    old_values: torch.Tensor
    """(B, n_values): one column per reward term with a per-term critic, else one."""
    advantages: torch.Tensor
    """(B, n_values), like ``old_values``."""
    returns: torch.Tensor
    """(B, n_values), like ``old_values``."""
    state: torch.Tensor | None = None
    teacher_actions: torch.Tensor | None = None
    """The scripted teacher's action at each transition's state (kickstarting), else None."""

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    def select(self, index: torch.Tensor) -> "Batch":
        return Batch(**{f.name: (None if getattr(self, f.name) is None else getattr(self, f.name)[index])
                        for f in fields(self)})

    @staticmethod
    def from_arrays(arrays: Mapping[str, Any]) -> "Batch":
        """A batch of numpy arrays (a worker's chunk), one per field; ``state`` may be None."""
        return Batch(**{f.name: (None if arrays.get(f.name) is None else torch.as_tensor(arrays[f.name]))
                        for f in fields(Batch)})

    @staticmethod
    def concat(batches: list["Batch"]) -> "Batch":
        """One batch of the transitions of ``batches``, in order."""
        return Batch(**{f.name: (None if getattr(batches[0], f.name) is None
                                 else torch.cat([getattr(b, f.name) for b in batches])) for f in fields(Batch)})


@dataclass
class LossStats:
    loss: float
    policy_loss: float
    value_loss: float
    entropy: float
    approx_kl: float
    clip_fraction: float
    dual_clip_fraction: float
    teacher_loss: float = 0.0
    """Kickstarting: the cross-entropy of the policy on the teacher's actions (0 without a teacher)."""
    teacher_agreement: float = 0.0
    """Kickstarting: the share of states where the policy's most likely action is the teacher's."""


def dual_clip_objective(ratio: torch.Tensor, advantages: torch.Tensor, clip: float, dual_clip: float) -> torch.Tensor:
    """The per-sample objective of Eq. 4 (to be maximised)."""
    clipped = torch.clamp(ratio, 1.0 - clip, 1.0 + clip)
    objective = torch.min(ratio * advantages, clipped * advantages)
    return torch.where(advantages < 0, torch.max(objective, dual_clip * advantages), objective)


def _standardise(x: torch.Tensor) -> torch.Tensor:
    return (x - x.mean(0)) / (x.std(0) + 1e-8)


def _columns(x: torch.Tensor) -> torch.Tensor:
    """Advantages or returns as (B, n_values): a scalar critic's (B,) become one column."""
    return x if x.dim() == 2 else x[:, None]


def _term_scale(spread: torch.Tensor, advantage_norm: str, power: float) -> torch.Tensor:
    """What each term's advantage is divided by before the sum, from the terms' spreads (n_values,)."""
    if advantage_norm == "sum":
        return torch.ones_like(spread)
    if advantage_norm == "per_term":
        return spread + 1e-8
    if advantage_norm == "power":
        return (spread + 1e-8) ** power
    raise ValueError(f"advantage_norm must be one of {', '.join(ADVANTAGE_NORMS)}, got {advantage_norm!r}")


def policy_advantages(advantages: torch.Tensor, normalize: bool, advantage_norm: str = "sum",
                      term_spread: torch.Tensor | None = None, power: float = 0.5) -> torch.Tensor:
    """The policy's advantage (B,) from per-term advantages (B, n_values).

    ``"sum"`` standardises their sum once, ``"per_term"`` standardises each term before summing, and
    ``"power"`` divides term ``k`` by ``term_spread[k] ** power`` (its standard deviation over the
    whole batch, so that a rare term's scale does not swing from minibatch to minibatch; this
    minibatch's when not given) before summing and standardising. ``normalize=False`` keeps the plain sum.
    """
    advantages = _columns(advantages)
    if not normalize or advantages.shape[0] < 2:
        return advantages.sum(-1)
    if advantage_norm == "per_term":
        return _standardise(advantages).sum(-1)
    spread = advantages.std(0) if term_spread is None else term_spread
    return _standardise((advantages / _term_scale(spread, advantage_norm, power)).sum(-1))


def advantage_shares(advantages: torch.Tensor, advantage_norm: str = "sum", power: float = 0.5) -> torch.Tensor:
    """Each term's share (n_values,) of the variance of the policy's advantage, over a whole batch, as
    :func:`policy_advantages` weighs the terms: ``cov(part_k, sum) / var(sum)``, which sums to 1. A term near
    0 does not move the policy; a negative share works against the others."""
    advantages = _columns(advantages)
    parts = (advantages - advantages.mean(0)) / _term_scale(advantages.std(0), advantage_norm, power)
    total = parts.sum(-1)
    return (parts * (total - total.mean())[:, None]).mean(0) / (total.var(unbiased=False) + 1e-12)


def action_share_weights(labels: torch.Tensor, n_actions: int, balance: float) -> torch.Tensor:
    """Per-action weights (n_actions,): each action's share of ``labels`` to the power ``-balance`` (0 for an
    action that never occurs). ``balance`` 0 weighs every label alike, 1 every action's labels alike."""
    counts = torch.bincount(labels.long(), minlength=n_actions).float()
    share = counts / counts.sum().clamp_min(1.0)
    return torch.where(counts > 0, share.clamp_min(1e-12) ** -balance, torch.zeros_like(share))


def teacher_label_weights(batch: Batch, n_actions: int, balance: float) -> torch.Tensor | None:
    """Per-action weights (n_actions,) of the teacher's cross-entropy, from the batch's allowed labels
    (:func:`action_share_weights`; None when the batch has no teacher labels or ``balance`` is 0)."""
    if batch.teacher_actions is None or balance <= 0.0 or len(batch) == 0:
        return None
    taught = batch.teacher_actions.long()
    allowed = batch.mask.bool().gather(-1, taught[:, None]).squeeze(-1)
    return action_share_weights(taught[allowed], n_actions, balance)


def ppo_loss(net: StyleActorCritic, batch: Batch, config: PPOConfig, advantage_norm: str = "sum",
             term_spread: torch.Tensor | None = None, power: float = 0.5,
             label_weights: torch.Tensor | None = None) -> tuple[torch.Tensor, LossStats]:
    """The dual-clip PPO loss of one (mini)batch (``term_spread`` and ``power``: :func:`policy_advantages`;
    ``label_weights``: :func:`teacher_label_weights`, None for the plain cross-entropy)."""
    logits, values = net(batch.obs, batch.style, batch.mask, batch.agent_ids, batch.state)
    log_probs_all = torch.log_softmax(logits, -1)
    log_probs = log_probs_all.gather(-1, batch.actions.long()[:, None]).squeeze(-1)
    advantages = policy_advantages(batch.advantages, config.normalize_advantages, advantage_norm, term_spread, power)
    ratio = torch.exp(log_probs - batch.old_log_probs)
    negative = advantages < 0
    policy_loss = -dual_clip_objective(ratio, advantages, config.clip, config.dual_clip).mean()
    returns = _columns(batch.returns)
    errors = values - returns
    if net.value_norm:  # in the standardised units the head predicts (PopArt)
        errors = errors / net.value_scale
    value_loss = (errors ** 2).sum(-1).mean()
    probs = torch.softmax(logits, -1)
    entropy = -(probs * log_probs_all).sum(-1).mean()
    loss = policy_loss + config.value_coef * value_loss - config.entropy_coef * entropy
    teacher_loss = teacher_agreement = torch.zeros(())
    if batch.teacher_actions is not None:
        taught = batch.teacher_actions.long()[:, None]
        weight = batch.mask.bool().gather(-1, taught).squeeze(-1).float()  # a masked action teaches nothing
        if label_weights is not None:
            weight = weight * label_weights[taught.squeeze(-1)]
        taught_log_probs = log_probs_all.gather(-1, taught).squeeze(-1)
        teacher_loss = -(taught_log_probs * weight).sum() / weight.sum().clamp_min(1e-8)
        if config.teacher_coef > 0.0:
            loss = loss + config.teacher_coef * teacher_loss
        teacher_agreement = (logits.argmax(-1, keepdim=True) == taught).float().mean()
    with torch.no_grad():
        stats = LossStats(
            loss=float(loss), policy_loss=float(policy_loss), value_loss=float(value_loss), entropy=float(entropy),
            approx_kl=float(((ratio - 1) - torch.log(ratio)).mean()),
            clip_fraction=float(((ratio - 1).abs() > config.clip).float().mean()),
            dual_clip_fraction=float((negative & (ratio * advantages < config.dual_clip * advantages)).float().mean()),
            teacher_loss=float(teacher_loss), teacher_agreement=float(teacher_agreement),
        )
    return loss, stats


def ppo_update(net: StyleActorCritic, optimizer: torch.optim.Optimizer, batch: Batch, config: PPOConfig,
               generator: torch.Generator, advantage_norm: str = "sum", power: float = 0.5) -> LossStats:
    """``epochs`` passes of shuffled minibatches; returns the stats averaged over minibatches."""
    size = len(batch)
    term_spread = None
    if advantage_norm == "power" and size > 1:
        term_spread = _columns(batch.advantages).std(0)
    label_weights = teacher_label_weights(batch, net.n_actions, config.teacher_balance)
    minibatch = max(1, size // config.num_minibatches)
    collected: list[LossStats] = []
    for _ in range(config.epochs):
        order = torch.randperm(size, generator=generator)
        for start in range(0, size - minibatch + 1, minibatch):
            loss, stats = ppo_loss(net, batch.select(order[start:start + minibatch]), config, advantage_norm,
                                   term_spread, power, label_weights)
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), config.max_grad_norm)
            optimizer.step()
            collected.append(stats)
    return LossStats(**{f.name: float(np.mean([getattr(s, f.name) for s in collected])) for f in fields(LossStats)})


def make_optimizer(net: StyleActorCritic, config: PPOConfig) -> torch.optim.Adam:
    return torch.optim.Adam(net.parameters(), lr=config.learning_rate, betas=(config.adam_beta1, config.adam_beta2))
