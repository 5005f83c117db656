"""Training and evaluating TALAR's heads on the instruction datasets (paper appendix D.3).

The encoder is frozen, so every instruction is encoded once and the heads are
trained on cached pooler outputs: the split is the paper's (80% of Normal,
Long, Short and Inference for training, the rest and all Unseen for test),
with a validation part of the training share for early stopping on its loss.
"""

from __future__ import annotations

import hashlib
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from torch import nn

from baselines.talar.encoder import EncoderConfig, FrozenEncoder
from baselines.talar.model import HeadsConfig, TalarHeads, TalarModel, build_heads
from envs.styles import get_spec
from lcmsp.instructions import TYPES, Instruction, InstructionSplit, load_instructions, split
from lcmsp.translator import degrees_to_style


@dataclass
class TrainConfig:
    """Everything one TALAR training run depends on."""

    seed: int = 0
    """Seed of the head initialisation and the minibatch order."""
    split_seed: int = 0
    """Seed of the train / validation / test split."""
    train_fraction: float = 0.8
    """Share of each trainable type used for training (paper: 80%)."""
    val_fraction: float = 0.15
    """Share of the training part held out for early stopping."""
    max_epochs: int = 500
    """Upper bound on passes over the training set."""
    patience: int = 50
    """Epochs without a better validation loss before stopping."""
    lr: float = 3e-3
    """Adam learning rate."""
    weight_decay: float = 3e-2
    """Adam (L2) weight decay on the heads."""
    batch_size: int = 32
    """Instructions per gradient step."""
    heads: HeadsConfig = field(default_factory=HeadsConfig)
    """Shape of the trained layer."""
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    """Which frozen encoder to use."""
    cache_dir: str | None = None
    """Folder for cached pooler outputs (one .npz per encoder); None caches in memory only."""


@dataclass
class Alignment:
    """Exact-match alignment: how many translated styles equal their label, per instruction type."""

    correct: dict[str, int]
    total: dict[str, int]
    per_head: dict[str, float]

    def accuracy(self, kind: str | None = None) -> float:
        if kind is None:
            total = sum(self.total.values())
            return sum(self.correct.values()) / total if total else float("nan")
        return self.correct.get(kind, 0) / self.total[kind] if self.total.get(kind) else float("nan")

    def to_json(self) -> dict:
        by_type = {kind: round(self.accuracy(kind), 4) for kind in TYPES if self.total.get(kind)}
        return {"by_type": by_type, "total": round(self.accuracy(), 4), "count": dict(self.total),
                "per_head": {k: round(v, 4) for k, v in self.per_head.items()}}


@dataclass
class TrainResult:
    model: TalarModel
    split: InstructionSplit
    test: Alignment
    majority_test: Alignment
    """The same test scored for a constant guess of each head's commonest training class."""
    epochs: int
    best_val_loss: float


# ------------------------------------------------------------------ caching
class EmbeddingCache:
    """Pooler outputs by text for one encoder, optionally persisted as .npz."""

    def __init__(self, encoder: FrozenEncoder, cache_dir: str | None = None) -> None:
        self.encoder = encoder
        self._vectors: dict[str, np.ndarray] = {}
        self._file: Path | None = None
        if cache_dir is not None:
            tag = f"{encoder.identity['fingerprint']}-{encoder.config.pooling}-{encoder.config.max_tokens}"
            self._file = Path(cache_dir) / f"talar-embeddings-{tag}.npz"
            if self._file.is_file():
                with np.load(self._file) as stored:
                    self._vectors = {key: stored[key] for key in stored.files}

    @staticmethod
    def _key(text: str) -> str:
        return hashlib.sha1(text.strip().encode("utf-8")).hexdigest()

    def embed(self, texts: Sequence[str]) -> np.ndarray:
        missing = sorted({t for t in texts if self._key(t) not in self._vectors})
        if missing:
            for text, vector in zip(missing, self.encoder.encode(missing)):
                self._vectors[self._key(text)] = vector
            if self._file is not None:
                self._file.parent.mkdir(parents=True, exist_ok=True)
                np.savez(self._file, **self._vectors)
        if not texts:
            return np.zeros((0, self.encoder.dim), dtype=np.float32)
        return np.stack([self._vectors[self._key(t)] for t in texts])


# ---------------------------------------------------------------- labelling
def head_labels(heads_module: TalarHeads, records: Sequence[Instruction]) -> np.ndarray:
    """Class index per head (n, heads) of each record's target."""
    rows = []
    for record in records:
        table = record.degrees()
        rows.append([head.class_of(table[head.key]) for head in heads_module.heads])
    return np.asarray(rows, dtype=np.int64).reshape(len(records), len(heads_module.heads))


def score(heads_module: TalarHeads, classes: np.ndarray, records: Sequence[Instruction]) -> Alignment:
    """Exact match of the translated style with each record's labelled style."""
    spec = get_spec(records[0].scenario) if records else None
    correct: Counter[str] = Counter()
    total: Counter[str] = Counter()
    for record, table in zip(records, heads_module.degrees_of(classes)):
        style, _ = degrees_to_style(spec, table)
        total[record.type] += 1
        correct[record.type] += int(np.array_equal(style, record.style()))
    labels = head_labels(heads_module, records)
    per_head = {
        head.key: float((classes[:, i] == labels[:, i]).mean()) if len(records) else float("nan")
        for i, head in enumerate(heads_module.heads)
    }
    return Alignment(dict(correct), dict(total), per_head)


def _mean_loss(logits: list[torch.Tensor], labels: torch.Tensor) -> torch.Tensor:
    loss_fn = nn.functional.cross_entropy
    return sum(loss_fn(l, labels[:, i]) for i, l in enumerate(logits)) / len(logits)


# ----------------------------------------------------------------- training
def fit_heads(
    heads_module: TalarHeads,
    train_x: np.ndarray, train_y: np.ndarray, val_x: np.ndarray, val_y: np.ndarray,
    config: TrainConfig,
) -> tuple[int, float]:
    """Adam on the summed head losses, early-stopped on validation loss; keeps the best weights.

    Returns the number of epochs run and the best validation loss (the
    training loss when there is no validation set).
    """
    generator = torch.Generator().manual_seed(config.seed)
    optimiser = torch.optim.Adam(heads_module.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    x, y = torch.as_tensor(train_x), torch.as_tensor(train_y)
    vx, vy = torch.as_tensor(val_x), torch.as_tensor(val_y)
    best_loss, best_state, since_best, epoch = float("inf"), None, 0, 0
    for epoch in range(1, config.max_epochs + 1):
        heads_module.train()
        order = torch.randperm(len(x), generator=generator)
        for start in range(0, len(x), config.batch_size):
            batch = order[start:start + config.batch_size]
            loss = _mean_loss(heads_module(x[batch]), y[batch])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        heads_module.eval()
        with torch.no_grad():
            monitor = _mean_loss(heads_module(vx), vy) if len(vx) else _mean_loss(heads_module(x), y)
        if monitor.item() < best_loss - 1e-5:
            best_loss, since_best = monitor.item(), 0
            best_state = {k: v.detach().clone() for k, v in heads_module.state_dict().items()}
        else:
            since_best += 1
            if since_best >= config.patience:
                break
    if best_state is not None:
        heads_module.load_state_dict(best_state)
    heads_module.eval()
    return epoch, best_loss


def majority_classes(train_y: np.ndarray, n: int) -> np.ndarray:
    """Each head's commonest training class, repeated n times: the chance-level reference."""
    majority = [np.bincount(train_y[:, i]).argmax() for i in range(train_y.shape[1])]
    return np.tile(np.asarray(majority, dtype=np.int64), (n, 1))


def train_talar(
    scenario: str,
    config: TrainConfig | None = None,
    records: Sequence[Instruction] | None = None,
    encoder: FrozenEncoder | None = None,
    cache: EmbeddingCache | None = None,
) -> TrainResult:
    """Train TALAR heads for a scenario on its instruction set (or the given records)."""
    config = config or TrainConfig()
    spec = get_spec(scenario)
    records = list(records) if records is not None else load_instructions(scenario)
    if not records or any(r.scenario != scenario for r in records):
        raise ValueError(f"give {scenario} instructions to train on")
    encoder = encoder or (cache.encoder if cache is not None else FrozenEncoder(config.encoder))
    cache = cache or EmbeddingCache(encoder, config.cache_dir)
    parts = split(records, config.train_fraction, config.val_fraction, config.split_seed)
    if not parts.train:
        raise ValueError(f"the split of {len(records)} {scenario} instructions left nothing to train on")
    torch.manual_seed(config.seed)
    module = TalarHeads(encoder.dim, build_heads(spec), config.heads)
    train_y, val_y = (head_labels(module, p) for p in (parts.train, parts.val))
    train_x, val_x, test_x = (cache.embed([r.text for r in p]) for p in (parts.train, parts.val, parts.test))
    module.fit_standardisation(train_x)
    epochs, best = fit_heads(module, train_x, train_y, val_x, val_y, config)
    classes, _ = module.predict(test_x)
    test = score(module, classes, parts.test)
    majority = score(module, majority_classes(train_y, len(parts.test)), parts.test)
    meta = {
        "split_seed": config.split_seed,
        "train_fraction": config.train_fraction,
        "val_fraction": config.val_fraction,
        "seed": config.seed,
        "epochs": epochs,
        "n_train": len(parts.train),
        "n_val": len(parts.val),
        "n_test": len(parts.test),
        "max_tokens": encoder.config.max_tokens,
        "test_alignment": test.to_json(),
        "train_config": {k: v for k, v in asdict(config).items() if k not in ("heads", "encoder", "cache_dir")},
    }
    model = TalarModel(scenario, spec.version, module, dict(encoder.identity), meta)
    return TrainResult(model, parts, test, majority, epochs, best)
