"""Train TALAR for the low-level scenarios and save the models (paper appendix D.3).

    .venv/bin/python scripts/train_talar.py                           # fine-tune all three, into baselines/talar/models/
    .venv/bin/python scripts/train_talar.py --seeds 0,1,2 --results /tmp/talar.jsonl --no-save   # the docs' tables
    .venv/bin/python scripts/train_talar.py --frozen --pooling pooler --seeds 0,1,2 --no-save    # the paper's frozen TALAR
    .venv/bin/python scripts/train_talar.py --best-epoch --seeds 0,1,2 --no-save   # no weight average (2026-12-16 recipe)
    .venv/bin/python scripts/train_talar.py --scenario highway --encoder-path /models/bert-base-uncased --out /tmp/talar

Runs on the CPU. Each seed sets both the split (which instructions are held
out) and the training (initialisation, dropout, batch order); the model of the
first seed is the one saved. With several seeds the last lines give each
type's exact alignment as mean ± std over them.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from baselines.talar.encoder import EncoderConfig, SentenceEncoder  # noqa: E402
from baselines.talar.train import EmbeddingCache, TrainConfig, train_talar  # noqa: E402
from baselines.talar.translator import MODELS_DIR  # noqa: E402
from lcmsp.instructions import TYPES, low_level_scenarios  # noqa: E402


SHIPPED_ENCODER_LAYERS = 4
"""Blocks of the encoder the shipped models run: the first 4 of MiniLM's 6, every one adapted
(docs/talar.md, "Latency": as accurate as all 6 with adapters on the upper three, about 0.7 of the time)."""


def _integers(flag: str):
    """An argparse type for ``flag``: integers separated by commas, at least one."""
    def parse(text: str) -> list[int]:
        try:
            values = [int(part) for part in text.split(",") if part.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} takes integers separated by commas, got {text!r}") from None
        if not values:
            raise argparse.ArgumentTypeError(f"{flag} needs at least one number")
        return values
    return parse


def summary_rows(runs: list[dict]) -> list[str]:
    """One line per scenario: each type's exact alignment and the total, mean ± std over the runs."""
    rows = []
    for scenario in dict.fromkeys(run["scenario"] for run in runs):
        mine = [run["test"] for run in runs if run["scenario"] == scenario]
        cells = []
        for kind in (*TYPES, "total"):
            values = [t["total"] if kind == "total" else t["by_type"].get(kind) for t in mine]
            values = [v for v in values if v is not None]
            cells.append(f"{kind} {np.mean(values):.3f}±{np.std(values):.3f}" if values else f"{kind} -")
        rows.append(f"{scenario} ({len(mine)} seeds): " + ", ".join(cells))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append", choices=low_level_scenarios(),
                        help="scenario to train (repeatable; default: all low-level scenarios)")
    parser.add_argument("--out", type=Path, default=MODELS_DIR, help="folder for <scenario>.pt")
    parser.add_argument("--no-save", action="store_true", help="measure only; write no model file")
    parser.add_argument("--encoder-path", default=None, help="a local BERT folder (default: packaged MiniLM)")
    parser.add_argument("--pooling", default="mean", choices=("pooler", "mean"))
    parser.add_argument("--encoder-layers", type=int, default=None,
                        help=f"run only the encoder's first N blocks (default: {SHIPPED_ENCODER_LAYERS} when fine-tuning the "
                             "packaged MiniLM, else all; docs/talar.md, Latency)")
    parser.add_argument("--lora-layers", type=_integers("--lora-layers"), default=None,
                        help="comma-separated blocks to adapt (default: every block the encoder runs)")
    parser.add_argument("--frozen", action="store_true", help="train the heads alone on the frozen encoder")
    parser.add_argument("--best-epoch", action="store_true",
                        help="fine-tune keeping the epoch with the best validation loss, not the weight average")
    parser.add_argument("--seeds", type=_integers("--seeds"), default=[0], help="comma-separated seeds (default 0)")
    parser.add_argument("--results", type=Path, default=None, help="append one JSON line per run to this file")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--cache-dir", default=None, help="folder to cache frozen-encoder outputs in")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)

    layers = args.encoder_layers
    if layers is None and not args.frozen and args.encoder_path is None:
        layers = SHIPPED_ENCODER_LAYERS
    encoder = SentenceEncoder(EncoderConfig(path=args.encoder_path, pooling=args.pooling, layers=layers))
    lora_layers = tuple(args.lora_layers or range(encoder.depth))
    cache = EmbeddingCache(encoder, args.cache_dir)
    if not args.no_save:
        args.out.mkdir(parents=True, exist_ok=True)
    runs = []
    for scenario in args.scenario or low_level_scenarios():
        for index, seed in enumerate(args.seeds):
            config = TrainConfig(seed=seed, split_seed=seed, encoder=encoder.config)
            config.finetune = replace(config.finetune, lora=replace(config.finetune.lora, layers=lora_layers))
            if args.frozen:
                config.finetune = None
            elif args.best_epoch:
                config.finetune = replace(config.finetune, max_epochs=10, average_from=None)
            result = train_talar(scenario, config, cache=cache)
            run = {
                "scenario": scenario, "seed": seed, "pooling": args.pooling, "encoder_layers": encoder.depth,
                "lora_layers": None if args.frozen else list(lora_layers),
                "encoder": "frozen" if args.frozen else "fine-tuned", "epochs": result.epochs,
                "kept": "best epoch" if args.frozen or args.best_epoch else "weight average",
                "best_val_loss": round(result.best_val_loss, 4), "seconds": round(result.seconds, 1),
                "test": result.test.to_json(), "majority_test_total": round(result.majority_test.accuracy(), 4),
            }
            if index == 0 and not args.no_save:
                path = args.out / f"{scenario}.pt"
                result.model.save(path)
                run.update(saved=str(path), bytes=path.stat().st_size)
            runs.append(run)
            print(json.dumps(run), flush=True)
            if args.results is not None:
                with args.results.open("a", encoding="utf-8") as handle:
                    handle.write(json.dumps(run) + "\n")
    if len(args.seeds) > 1:
        print("\n".join(summary_rows(runs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
