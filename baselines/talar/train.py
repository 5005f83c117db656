"""Training and evaluating TALAR on the instruction datasets (paper appendix D.3).

The split is the paper's (80% of Normal, Long, Short and Inference for
training, the rest and all Unseen for test), with a validation part of the
training share for early stopping on its loss. Two variants:

* **fine-tuned** (the default, as the paper trains it): the heads are first fitted on the
  frozen encoder's outputs, then the encoder's LoRA adapters and the heads are
  trained together for a fixed number of epochs, and the model kept is the
  average of their weights over the later epochs (or, as an option, the single
  epoch with the best validation loss, early-stopped);
* **frozen** (``TrainConfig.finetune = None``): every instruction is encoded once
  and only the heads are trained, on cached encoder outputs.
"""

from __future__ import annotations

import hashlib
import time
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from torch import nn

from baselines.talar.adapter import LoraSettings
from baselines.talar.encoder import EncoderConfig, SentenceEncoder
from baselines.talar.model import HeadsConfig, TalarHeads, TalarModel, build_heads
from envs.styles import get_spec
from lcmsp.instructions import TYPES, Instruction, InstructionSplit, load_instructions, split
from lcmsp.translator import degrees_to_style


@dataclass
class FinetuneConfig:
    """Fine-tuning the encoder's adapters together with the heads."""

    lora: LoraSettings = field(default_factory=LoraSettings)
    """Where the adapters sit and their rank."""
    max_epochs: int = 14
    """Upper bound on passes over the training set."""
    patience: int = 3
    """Epochs without a better validation loss before stopping (only without ``average_from``)."""
    average_from: int | None = 4
    """First epoch of the weight average (stochastic weight averaging, Izmailov et al. 2018): the model
    kept is the mean of the adapters and heads after each epoch from this one to ``max_epochs``, a fixed
    schedule. None keeps the single epoch with the best validation loss instead, early-stopped."""
    encoder_lr: float = 2e-3
    """AdamW learning rate of the adapters."""
    heads_lr: float = 2e-3
    """AdamW learning rate of the heads (already fitted on frozen outputs)."""
    heads_dropout: float = 0.1
    """Dropout on the heads' input, in place of ``HeadsConfig.dropout`` (tuned for the frozen variant)."""
    weight_decay: float = 1e-2
    """AdamW weight decay of adapters and heads."""
    batch_size: int = 32
    """Instructions per gradient step (batched by similar length, to pad little)."""

    def __post_init__(self) -> None:
        if self.average_from is not None and not 1 <= self.average_from <= self.max_epochs:
            raise ValueError(f"finetune.average_from is {self.average_from}: give an epoch from 1 to "
                             f"max_epochs ({self.max_epochs}), or None to keep the best single epoch")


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
    """Folder for cached frozen-encoder outputs (one .npz per encoder); None caches in memory only."""
    finetune: FinetuneConfig | None = field(default_factory=FinetuneConfig)
    """Fine-tune the encoder with the heads; None trains the heads alone on the frozen encoder."""


@dataclass
class Alignment:
    """Exact-match alignment: how many translated styles equal their label, per instruction type."""

    correct: dict[str, int]
    total: dict[str, int]
    per_head: dict[str, float]
    per_head_by_type: dict[str, dict[str, float]] = field(default_factory=dict)
    """Accuracy of each head on the instructions of each type."""

    def accuracy(self, kind: str | None = None) -> float:
        if kind is None:
            total = sum(self.total.values())
            return sum(self.correct.values()) / total if total else float("nan")
        return self.correct.get(kind, 0) / self.total[kind] if self.total.get(kind) else float("nan")

    def to_json(self) -> dict:
        by_type = {kind: round(self.accuracy(kind), 4) for kind in TYPES if self.total.get(kind)}
        return {"by_type": by_type, "total": round(self.accuracy(), 4), "count": dict(self.total),
                "per_head": {k: round(v, 4) for k, v in self.per_head.items()},
                "per_head_by_type": {kind: {k: round(v, 4) for k, v in heads.items()}
                                     for kind, heads in self.per_head_by_type.items()}}


@dataclass
class TrainResult:
    model: TalarModel
    encoder: SentenceEncoder
    """The encoder the test was scored with (with its trained adapters when fine-tuned)."""
    split: InstructionSplit
    test: Alignment
    majority_test: Alignment
    """The same test scored for a constant guess of each head's commonest training class."""
    epochs: int
    """Epochs of the last stage (fine-tuning, or the heads alone when frozen)."""
    best_val_loss: float
    seconds: float = 0.0
    """Wall time of the training run."""


# ------------------------------------------------------------------ caching
class EmbeddingCache:
    """Pooler outputs by text for one encoder, optionally persisted as .npz."""

    def __init__(self, encoder: SentenceEncoder, cache_dir: str | None = None) -> None:
        self.encoder = encoder
        self._vectors: dict[str, np.ndarray] = {}
        self._file: Path | None = None
        if cache_dir is not None:
            tag = f"{encoder.identity['fingerprint']}-{encoder.config.pooling}-{encoder.config.max_tokens}"
            if encoder.depth != encoder.full_depth:
                tag += f"-{encoder.depth}blocks"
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
    hits = classes == labels
    per_head = {
        head.key: float(hits[:, i].mean()) if len(records) else float("nan")
        for i, head in enumerate(heads_module.heads)
    }
    kinds = np.asarray([record.type for record in records])
    per_head_by_type = {
        kind: {head.key: float(hits[kinds == kind, i].mean()) for i, head in enumerate(heads_module.heads)}
        for kind in TYPES if (kinds == kind).any()
    }
    return Alignment(dict(correct), dict(total), per_head, per_head_by_type)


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


def _length_batches(lengths: Sequence[int], batch_size: int, generator: torch.Generator) -> list[list[int]]:
    """Shuffled minibatches of similar-length texts: sorted within chunks of eight batches, then shuffled."""
    order = torch.randperm(len(lengths), generator=generator).tolist()
    chunk = batch_size * 8
    batches: list[list[int]] = []
    for start in range(0, len(order), chunk):
        part = sorted(order[start:start + chunk], key=lambda i: lengths[i])
        batches.extend(part[j:j + batch_size] for j in range(0, len(part), batch_size))
    return [batches[i] for i in torch.randperm(len(batches), generator=generator).tolist()]


def finetune(
    encoder: SentenceEncoder,
    heads_module: TalarHeads,
    train_texts: Sequence[str], train_y: np.ndarray, val_texts: Sequence[str], val_y: np.ndarray,
    config: TrainConfig,
) -> tuple[int, float]:
    """AdamW on adapters and heads together; keeps their weight average, or the best epoch.

    With ``average_from`` set, every epoch up to ``max_epochs`` runs and the weights kept are the
    mean of those after epochs ``average_from`` to ``max_epochs``. Without it, training stops when
    the validation loss has not fallen for ``patience`` epochs and the best epoch is kept.
    Returns the number of epochs run and the kept model's validation loss.
    """
    settings = config.finetune
    assert settings is not None
    torch.manual_seed(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    outside = [i for i in settings.lora.layers if not 0 <= i < encoder.depth]
    if outside:
        raise ValueError(f"LoRA layers {outside} are not blocks of this encoder, which runs blocks 0-{encoder.depth - 1}; "
                         "adapt blocks it keeps (FinetuneConfig.lora.layers)")
    # Blocks below the lowest adapted one never change: their outputs are computed once.
    below = min(settings.lora.layers)
    train_states = encoder.hidden_below(list(train_texts), below)
    val_states = encoder.hidden_below(list(val_texts), below) if len(val_texts) else train_states
    adapter_params = encoder.start_finetuning(settings.lora)
    trained = list(adapter_params) + list(heads_module.parameters())
    optimiser = torch.optim.AdamW(
        [{"params": adapter_params, "lr": settings.encoder_lr},
         {"params": list(heads_module.parameters()), "lr": settings.heads_lr}],
        weight_decay=settings.weight_decay,
    )
    y = torch.as_tensor(train_y)
    vy = torch.as_tensor(val_y) if len(val_texts) else y
    lengths = [len(state) for state in train_states]

    def validation_loss() -> float:
        encoder.model.eval()
        heads_module.eval()
        with torch.no_grad():
            pooled = torch.cat([encoder.pool_from(val_states[i:i + 64], below) for i in range(0, len(val_states), 64)])
            return _mean_loss(heads_module(pooled), vy).item()

    def snapshot() -> tuple[dict, dict]:
        return encoder.adapter_state(), {k: v.clone() for k, v in heads_module.state_dict().items()}

    averaging = settings.average_from is not None
    since_best, epoch = 0, 0
    # Early stopping compares each epoch with the start; the average is scored once, at the end.
    best_loss, best = (float("inf"), None) if averaging else (validation_loss(), snapshot())
    average: list[torch.Tensor] = []
    for epoch in range(1, settings.max_epochs + 1):
        encoder.model.train()
        heads_module.train()
        for batch in _length_batches(lengths, settings.batch_size, generator):
            pooled = encoder.pool_from([train_states[i] for i in batch], below)
            loss = _mean_loss(heads_module(pooled), y[batch])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        if averaging:
            if epoch >= settings.average_from:
                n = epoch - settings.average_from  # epochs averaged so far
                current = [p.detach().clone() for p in trained]
                average = current if n == 0 else [a + (c - a) / (n + 1) for a, c in zip(average, current)]
            continue
        monitor = validation_loss()
        if monitor < best_loss - 1e-5:
            best_loss, since_best, best = monitor, 0, snapshot()
        else:
            since_best += 1
            if since_best >= settings.patience:
                break
    if averaging:
        with torch.no_grad():
            for p, a in zip(trained, average):
                p.copy_(a)
        best_loss, best = validation_loss(), snapshot()
    encoder.set_adapter_state(best[0])
    heads_module.load_state_dict(best[1])
    encoder.model.eval()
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
    encoder: SentenceEncoder | None = None,
    cache: EmbeddingCache | None = None,
) -> TrainResult:
    """Train TALAR for a scenario on its instruction set (or the given records).

    ``encoder`` / ``cache`` give the frozen encoder (and its cached outputs) to
    start from; fine-tuning adapts a fresh copy of it, so they can be shared
    between runs.
    """
    config = config or TrainConfig()
    started = time.perf_counter()
    spec = get_spec(scenario)
    records = list(records) if records is not None else load_instructions(scenario)
    if not records or any(r.scenario != scenario for r in records):
        raise ValueError(f"give {scenario} instructions to train on")
    encoder = encoder or (cache.encoder if cache is not None else SentenceEncoder(config.encoder))
    cache = cache or EmbeddingCache(encoder, config.cache_dir)
    parts = split(records, config.train_fraction, config.val_fraction, config.split_seed)
    if not parts.train:
        raise ValueError(f"the split of {len(records)} {scenario} instructions left nothing to train on")
    torch.manual_seed(config.seed)
    heads_config = config.heads if config.finetune is None else replace(config.heads, dropout=config.finetune.heads_dropout)
    module = TalarHeads(encoder.dim, build_heads(spec), heads_config)
    train_y, val_y = (head_labels(module, p) for p in (parts.train, parts.val))
    train_x, val_x = (cache.embed([r.text for r in p]) for p in (parts.train, parts.val))
    module.fit_standardisation(train_x)
    epochs, best = fit_heads(module, train_x, train_y, val_x, val_y, config)
    used, adapter = encoder, None
    if config.finetune is not None:
        used = SentenceEncoder(encoder.config)
        epochs, best = finetune(used, module, [r.text for r in parts.train], train_y,
                                [r.text for r in parts.val], val_y, config)
        adapter = {"settings": config.finetune.lora.to_json(), "state": used.adapter_state()}
        test_x = used.encode([r.text for r in parts.test])
    else:
        test_x = cache.embed([r.text for r in parts.test])
    classes, _ = module.predict(test_x)
    test = score(module, classes, parts.test)
    majority = score(module, majority_classes(train_y, len(parts.test)), parts.test)
    train_config = {k: v for k, v in asdict(config).items() if k not in ("heads", "encoder", "cache_dir", "finetune")}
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
        "finetuned": config.finetune is not None,
        "test_alignment": test.to_json(),
        "train_config": train_config,
        "finetune_config": _plain(asdict(config.finetune)) if config.finetune is not None else None,
    }
    model = TalarModel(scenario, spec.version, module, dict(encoder.identity), meta, adapter)
    return TrainResult(model, used, parts, test, majority, epochs, best, time.perf_counter() - started)


def _plain(value):
    """Tuples as lists, so the config survives ``torch.load(weights_only=True)`` as plain data."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
