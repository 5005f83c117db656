"""Train TALAR's heads for the low-level scenarios and save them (paper appendix D.3).

    .venv/bin/python scripts/train_talar.py                      # all three, into baselines/talar/models/
    .venv/bin/python scripts/train_talar.py --scenario highway --encoder-path /models/bert-base-uncased --out /tmp/talar
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from baselines.talar.encoder import EncoderConfig, FrozenEncoder  # noqa: E402
from baselines.talar.train import EmbeddingCache, TrainConfig, train_talar  # noqa: E402
from baselines.talar.translator import MODELS_DIR  # noqa: E402
from lcmsp.instructions import LOW_LEVEL_SCENARIOS  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append", choices=LOW_LEVEL_SCENARIOS,
                        help="scenario to train (repeatable; default: all low-level scenarios)")
    parser.add_argument("--out", type=Path, default=MODELS_DIR, help="folder for <scenario>.pt")
    parser.add_argument("--encoder-path", default=None, help="a local BERT folder (default: packaged MiniLM)")
    parser.add_argument("--pooling", default="pooler", choices=("pooler", "mean"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--split-seed", type=int, default=0)
    parser.add_argument("--cache-dir", default=None, help="folder to cache encoder outputs in")
    args = parser.parse_args(argv)

    encoder = FrozenEncoder(EncoderConfig(path=args.encoder_path, pooling=args.pooling))
    cache = EmbeddingCache(encoder, args.cache_dir)
    args.out.mkdir(parents=True, exist_ok=True)
    for scenario in args.scenario or LOW_LEVEL_SCENARIOS:
        config = TrainConfig(seed=args.seed, split_seed=args.split_seed, encoder=encoder.config)
        result = train_talar(scenario, config, cache=cache)
        path = args.out / f"{scenario}.pt"
        result.model.save(path)
        print(json.dumps({
            "scenario": scenario, "saved": str(path), "bytes": path.stat().st_size, "epochs": result.epochs,
            "best_val_loss": round(result.best_val_loss, 4), "test": result.test.to_json(),
            "majority_test_total": round(result.majority_test.accuracy(), 4),
        }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
