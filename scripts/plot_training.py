"""Plot a run's training curves (episode return, return per reward term) from its progress.jsonl.

    .venv/bin/python scripts/plot_training.py checkpoints/highway   # writes checkpoints/highway/training_curve.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    progress = args.run_dir / "progress.jsonl"
    if not progress.exists():
        raise SystemExit(f"no progress.jsonl in {args.run_dir}")
    records = [json.loads(line) for line in progress.read_text().splitlines() if line.strip()]
    steps = [r["env_steps"] for r in records]
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    left.plot(steps, [r["mean_return"] for r in records])
    left.set(title="mean episode return", xlabel="env steps")
    terms = sorted({name for r in records for name in r["term_returns"]})
    for name in terms:
        right.plot(steps, [r["term_returns"].get(name) for r in records], label=name)
    right.set(title="return per reward term", xlabel="env steps")
    right.legend(fontsize=7)
    fig.tight_layout()
    out = args.out or args.run_dir / "training_curve.png"
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
