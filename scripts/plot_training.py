"""Plot a run's training curves (episode return, return per reward term, style response) from its progress.jsonl.

The third panel shows, per style parameter, the indicator's mean in episodes
with the parameter high minus those with it low (``style_metrics``), as a
rolling mean over ``--window`` updates: it leaves 0 when the policy starts to
follow that style. A self-play run (5v5) gets a fourth panel: the learner's
Elo-style rating and its win rate against each kind of opponent (the pool's
snapshots, the built-in AI) over training.

    .venv/bin/python scripts/plot_training.py checkpoints/highway   # writes checkpoints/highway/training_curve.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _rolling(values: list, window: int) -> list:
    """Mean of the last ``window`` values that are not None, at every point."""
    out = []
    for end in range(1, len(values) + 1):
        recent = [v for v in values[max(0, end - window):end] if v is not None]
        out.append(sum(recent) / len(recent) if recent else None)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--window", type=int, default=20, help="updates in the style panel's rolling mean")
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    progress = args.run_dir / "progress.jsonl"
    if not progress.exists():
        raise SystemExit(f"no progress.jsonl in {args.run_dir}")
    records = [json.loads(line) for line in progress.read_text().splitlines() if line.strip()]
    steps = [r["env_steps"] for r in records]
    selfplay = any(r.get("learner_rating") is not None for r in records)
    fig, axes = plt.subplots(1, 4 if selfplay else 3, figsize=(21 if selfplay else 16, 4))
    left, right, styles = axes[:3]
    finished = [(step, r["mean_return"]) for step, r in zip(steps, records) if r["mean_return"] is not None]
    left.plot([x for x, _ in finished], [y for _, y in finished], marker="." if len(finished) < 200 else None)
    left.set(title="mean episode return (updates that finished episodes)", xlabel="env steps")
    terms = sorted({name for r in records for name in r["term_returns"]})
    for name in terms:
        right.plot(steps, _rolling([r["term_returns"].get(name) for r in records], args.window), label=name)
    right.set(title=f"return per reward term ({args.window}-update mean)", xlabel="env steps")
    right.legend(fontsize=7)
    for name in sorted({key for r in records for key in r.get("style_metrics", {})}):
        smoothed = _rolling([r.get("style_metrics", {}).get(name) for r in records], args.window)
        metric, param = name.split("|")
        styles.plot(steps, smoothed, label=f"{param.removesuffix('_high_minus_low')} ({metric})")
    styles.axhline(0.0, color="grey", linewidth=0.8)
    styles.set(title=f"style response, high minus low ({args.window}-update mean)", xlabel="env steps")
    styles.legend(fontsize=7)
    if selfplay:
        _plot_selfplay(axes[3], steps, records)
    fig.tight_layout()
    out = args.out or args.run_dir / "training_curve.png"
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


def _plot_selfplay(axis, steps: list, records: list[dict]) -> None:
    """The learner's rating (left axis) and its win rate against snapshots and the built-in AI (right axis)."""
    axis.plot(steps, [r.get("learner_rating") for r in records], color="black", label="learner rating")
    axis.set(title="self-play: rating and win rate", xlabel="env steps", ylabel="Elo-style rating")
    rates = axis.twinx()
    for kind, test in (("snapshots", lambda name: name.startswith("snapshot")),
                       ("built-in AI", lambda name: name.startswith("builtin"))):
        series = []
        for r in records:
            games = [(v["win_rate"], v["games"]) for name, v in r.get("opponents", {}).items() if test(name) and v["games"]]
            total = sum(g for _, g in games)
            series.append(sum(w * g for w, g in games) / total if total else None)
        rates.plot(steps, series, linestyle="--", label=f"win rate vs {kind}")
    rates.set(ylabel="win rate", ylim=(0.0, 1.0))
    lines = axis.get_legend_handles_labels()[0] + rates.get_legend_handles_labels()[0]
    axis.legend(lines, [line.get_label() for line in lines], fontsize=7)


if __name__ == "__main__":
    main()
