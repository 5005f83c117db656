"""TALAR's trained part: a fully connected layer with one classification head per meta-behaviour.

The heads come from the scenario's :class:`~envs.styles.StyleSpec`, never from
a hand-written list, and every class is a *degree* of the shared degree table
(:mod:`lcmsp.translator`), so TALAR and DTP report alike:

* a Float parameter has three classes, ``low``, ``neutral`` and ``high``, with
  degrees 0, 5 and 10 (style 0, 0.5 and 1). The instruction sets label Float
  targets only at the extremes (paper appendix C), and an untargeted parameter
  is neutral, so these three are every value a label can take;
* an option group of n options has n + 1 classes: ``no preference`` (degree
  -1, every option off) and one per option (degree i, option i on alone).

A saved model is one small ``.pt`` file holding plain tensors and strings
(loadable with ``torch.load(weights_only=True)`` and this module alone): the
head weights, the scenario, the spec version and head layout it was trained
for, the identity of the packaged encoder it starts from and, for a
fine-tuned model, the encoder's LoRA adapters (:mod:`baselines.talar.adapter`).
Format 1 files (frozen-encoder heads only) still load.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch
from torch import nn

from envs.styles import StyleSpec, get_spec
from lcmsp.translator import FLOAT_DEGREES, NO_PREFERENCE

FORMAT = "lcmsp-talar-heads"
FORMAT_VERSION = 2
_READABLE_VERSIONS = (1, 2)
FLOAT_CLASS_DEGREES: tuple[int, ...] = (0, FLOAT_DEGREES // 2, FLOAT_DEGREES)
FLOAT_CLASS_LABELS: tuple[str, ...] = ("low", "neutral", "high")


@dataclass(frozen=True)
class Head:
    """One classification head: the degree-table key it fills and its classes as degrees."""

    key: str
    degrees: tuple[int, ...]
    labels: tuple[str, ...]

    @property
    def n_classes(self) -> int:
        return len(self.degrees)

    def class_of(self, degree: int) -> int:
        """The class index of a degree, or ``ValueError`` when the head cannot express it."""
        try:
            return self.degrees.index(int(degree))
        except ValueError:
            raise ValueError(f"head {self.key!r} has no class for degree {degree}; its degrees are {self.degrees}") from None


def build_heads(spec: StyleSpec) -> tuple[Head, ...]:
    """One head per Float parameter, then one per option group, in degree-table order."""
    heads = [Head(p.name, FLOAT_CLASS_DEGREES, FLOAT_CLASS_LABELS) for p in spec.float_params]
    for group in spec.groups:
        degrees = (NO_PREFERENCE, *range(len(group.options)))
        heads.append(Head(group.name, degrees, ("no preference", *group.option_labels)))
    return tuple(heads)


def head_layout(heads: tuple[Head, ...]) -> list[list]:
    """A plain description of the heads, stored in the file to detect a changed spec."""
    return [[head.key, list(head.degrees)] for head in heads]


@dataclass
class HeadsConfig:
    """Shape of the trained layer."""

    hidden: int = 0
    """Width of an optional hidden layer; 0 (the paper's reading) is one FC layer whose outputs are the heads."""
    dropout: float = 0.4
    """Dropout on the standardised encoder vector (and the hidden layer) while training."""


class TalarHeads(nn.Module):
    """Encoder vector -> standardisation -> FC layer -> one logit vector per head.

    The standardisation (per-feature mean and spread of the training vectors)
    is fitted once before training and saved with the weights: BERT pooler
    outputs are tanh values of very different scales, and without it a single
    linear layer trains slowly and unevenly.
    """

    def __init__(self, input_dim: int, heads: tuple[Head, ...], config: HeadsConfig | None = None) -> None:
        super().__init__()
        self.config = config or HeadsConfig()
        self.heads = heads
        self.input_dim = input_dim
        if self.config.hidden > 0:
            self.trunk: nn.Module = nn.Sequential(
                nn.Dropout(self.config.dropout), nn.Linear(input_dim, self.config.hidden), nn.ReLU(),
                nn.Dropout(self.config.dropout),
            )
            width = self.config.hidden
        else:
            self.trunk = nn.Dropout(self.config.dropout)
            width = input_dim
        self.outputs = nn.ModuleList(nn.Linear(width, head.n_classes) for head in heads)
        self.register_buffer("input_mean", torch.zeros(input_dim))
        self.register_buffer("input_scale", torch.ones(input_dim))

    def fit_standardisation(self, pooled: np.ndarray) -> None:
        """Set the input standardisation from training vectors (n, input_dim)."""
        x = torch.as_tensor(pooled, dtype=torch.float32)
        self.input_mean.copy_(x.mean(dim=0))
        self.input_scale.copy_(x.std(dim=0, unbiased=False).clamp_min(1e-6))

    def forward(self, pooled: torch.Tensor) -> list[torch.Tensor]:
        features = self.trunk((pooled - self.input_mean) / self.input_scale)
        return [output(features) for output in self.outputs]

    @torch.no_grad()
    def predict(self, pooled: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Chosen class (n, heads) and its probability (n, heads), in eval mode."""
        was_training = self.training
        if was_training:
            self.eval()
        with torch.no_grad():
            logits = self.forward(torch.as_tensor(pooled, dtype=torch.float32))
        if was_training:
            self.train()
        probs = [torch.softmax(l, dim=-1) for l in logits]
        classes = torch.stack([p.argmax(dim=-1) for p in probs], dim=1)
        confidence = torch.stack([p.max(dim=-1).values for p in probs], dim=1)
        return classes.numpy(), confidence.numpy()

    def degrees_of(self, classes: np.ndarray) -> list[dict[str, int]]:
        """Class indices (n, heads) as degree tables."""
        return [{head.key: head.degrees[int(c)] for head, c in zip(self.heads, row)} for row in classes]


@dataclass
class TalarModel:
    """Trained heads plus everything needed to check they fit the installed spec and encoder."""

    scenario: str
    spec_version: int
    heads: TalarHeads
    encoder: dict[str, Any]
    """The identity of the packaged encoder (:attr:`SentenceEncoder.identity`) the model starts from."""
    meta: dict[str, Any]
    """Training facts kept for reports: split seed and fractions, accuracies."""
    adapter: dict[str, Any] | None = None
    """For a fine-tuned encoder: ``{"settings": LoraSettings.to_json(), "state": {name: tensor}}``; None when frozen."""

    @property
    def finetuned(self) -> bool:
        return self.adapter is not None

    def save(self, path: str | Path) -> None:
        torch.save(
            {
                "format": FORMAT,
                "format_version": FORMAT_VERSION,
                "scenario": self.scenario,
                "spec_version": self.spec_version,
                "head_layout": head_layout(self.heads.heads),
                "input_dim": self.heads.input_dim,
                "heads_config": asdict(self.heads.config),
                "encoder": dict(self.encoder),
                "meta": dict(self.meta),
                "state_dict": {k: v.detach().clone() for k, v in self.heads.state_dict().items()},
                "adapter_settings": dict(self.adapter["settings"]) if self.adapter else None,
                "adapter_state": {k: v.detach().clone() for k, v in self.adapter["state"].items()}
                if self.adapter else None,
            },
            Path(path),
        )


def load_model(path: str | Path, spec: StyleSpec | None = None) -> TalarModel:
    """Load saved heads, refusing a file made for another spec version or head layout."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no TALAR model at {path}; train one with scripts/train_talar.py")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises many types for a foreign file
        raise ValueError(f"{path} is not a TALAR model file ({error.__class__.__name__}: {error})") from None
    if not isinstance(blob, Mapping) or blob.get("format") != FORMAT:
        raise ValueError(f"{path} is not a TALAR model file (format {blob.get('format') if isinstance(blob, Mapping) else None!r})")
    if blob.get("format_version") not in _READABLE_VERSIONS:
        raise ValueError(
            f"{path} has TALAR file format {blob.get('format_version')}; this code reads {', '.join(map(str, _READABLE_VERSIONS))}"
        )
    scenario = blob["scenario"]
    spec = spec or get_spec(scenario)
    if spec.scenario != scenario:
        raise ValueError(f"{path} holds a TALAR model for {scenario!r}, not {spec.scenario!r}")
    heads = build_heads(spec)
    if blob["spec_version"] != spec.version or blob["head_layout"] != head_layout(heads):
        raise ValueError(
            f"{path} was trained for the {scenario} style spec v{blob['spec_version']} "
            f"(heads {[k for k, _ in blob['head_layout']]}); the installed spec is v{spec.version} "
            f"(heads {[h.key for h in heads]}). Retrain it: python scripts/train_talar.py --scenario {scenario}"
        )
    module = TalarHeads(int(blob["input_dim"]), heads, HeadsConfig(**blob["heads_config"]))
    module.load_state_dict(blob["state_dict"])
    module.eval()
    adapter = None
    if blob.get("adapter_state"):
        adapter = {"settings": dict(blob["adapter_settings"]), "state": dict(blob["adapter_state"])}
    return TalarModel(scenario, int(blob["spec_version"]), module, dict(blob["encoder"]), dict(blob["meta"]), adapter)
