"""LoRA adapters: what fine-tuning TALAR's encoder changes, small enough to ship (paper appendix D.3).

The paper fine-tunes its BERT together with the classification layer. A full
copy of even the small all-MiniLM-L6-v2 is about 90 MB per scenario, so the
encoder is fine-tuned through low-rank adapters (LoRA, via ``peft``) on the
linear layers of its transformer blocks: only the adapter matrices are
trained and saved (about 1.3 MB at rank 16 on three blocks), and loading merges them into the
packaged encoder's weights, so a fine-tuned translator runs as fast as a
frozen one.

The adapter is plain data: :class:`LoraSettings` (a few numbers and names) and
a state dict of tensors, both stored in the TALAR model file.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Mapping

import torch
from torch import nn


@dataclass
class LoraSettings:
    """Where the adapters sit and how large they are."""

    rank: int = 16
    """Rank r of each low-rank update B @ A."""
    alpha: float = 16.0
    """Scale of the update (alpha / r), as in the LoRA paper."""
    dropout: float = 0.1
    """Dropout on the adapter input while training."""
    targets: tuple[str, ...] = ("query", "key", "value", "dense")
    """Linear layers adapted, by module name ("dense" covers attention output, intermediate and output)."""
    layers: tuple[int, ...] = (3, 4, 5)
    """Transformer blocks adapted: the upper half of MiniLM-L6, so the lower half's outputs can be
    computed once (a CPU budget; the paper tunes all of BERT). The pooler is never adapted."""

    def to_json(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_json(cls, raw: Mapping[str, Any]) -> "LoraSettings":
        known = {k: raw[k] for k in ("rank", "alpha", "dropout") if k in raw}
        return cls(**known, targets=tuple(raw["targets"]), layers=tuple(int(i) for i in raw["layers"]))


def _config(settings: LoraSettings):
    from peft import LoraConfig

    return LoraConfig(
        r=settings.rank, lora_alpha=settings.alpha, lora_dropout=settings.dropout,
        target_modules=list(settings.targets), layers_to_transform=list(settings.layers), layers_pattern="layer",
    )


def attach(model: nn.Module, settings: LoraSettings) -> nn.Module:
    """Wrap ``model`` with fresh trainable adapters; every original weight stays frozen.

    The adapter initialisation draws from torch's global RNG, so seed it first.
    """
    from peft import get_peft_model

    for parameter in model.parameters():
        parameter.requires_grad_(False)
    return get_peft_model(model, _config(settings))


def adapter_state(peft_model: nn.Module) -> dict[str, torch.Tensor]:
    """The adapter weights alone (what fine-tuning changed), detached copies on the CPU."""
    from peft import get_peft_model_state_dict

    return {k: v.detach().cpu().clone() for k, v in get_peft_model_state_dict(peft_model).items()}


def load_state(peft_model: nn.Module, state: Mapping[str, torch.Tensor]) -> None:
    """Put saved adapter weights into an attached model, refusing missing or unexpected ones."""
    from peft import set_peft_model_state_dict

    expected = set(adapter_state(peft_model))
    if expected != set(state):
        missing, extra = sorted(expected - set(state)), sorted(set(state) - expected)
        raise ValueError(f"adapter weights do not fit the settings: missing {missing[:3]}, unexpected {extra[:3]}")
    set_peft_model_state_dict(peft_model, dict(state))


def merged(model: nn.Module, settings: LoraSettings, state: Mapping[str, torch.Tensor]) -> nn.Module:
    """``model`` with the saved adapters folded into its weights: a plain, frozen encoder again."""
    wrapped = attach(model, settings)
    load_state(wrapped, state)
    plain = wrapped.merge_and_unload()
    plain.eval()
    for parameter in plain.parameters():
        parameter.requires_grad_(False)
    return plain
