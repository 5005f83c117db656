"""The report's figures, drawn with matplotlib's object API (no pyplot, no display needed).

Each function takes the rows of one table (:mod:`lcmsp.evaluation.report`)
and writes one PNG; none computes a statistic of its own.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

_DPI = 110


def _figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=_DPI, layout="constrained")


def _save(figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path)
    return path


def grouped_bars(
    rows: Sequence[Mapping[str, Any]], value: str, error: str, path: Path, title: str, ylabel: str,
    group: str = "type", series: str = "translator", percent: bool = True,
) -> Path:
    """Bars per ``group`` (instruction type), one per ``series`` (translator), with std error bars (Figures 4, 11)."""
    groups = list(dict.fromkeys(r[group] for r in rows))
    names = list(dict.fromkeys(r[series] for r in rows))
    scale = 100.0 if percent else 1.0
    figure = _figure(max(5.0, 1.1 * len(groups) * max(1, len(names)) * 0.6 + 2), 3.6)
    axes = figure.add_subplot()
    width = 0.8 / max(1, len(names))
    for k, name in enumerate(names):
        lookup = {r[group]: r for r in rows if r[series] == name}
        x = np.arange(len(groups)) + (k - (len(names) - 1) / 2) * width
        heights = [scale * lookup[g][value] if g in lookup else 0.0 for g in groups]
        errors = [scale * lookup[g][error] if g in lookup else 0.0 for g in groups]
        axes.bar(x, heights, width, yerr=errors, capsize=3, label=str(name))
    axes.set_xticks(np.arange(len(groups)), [str(g) for g in groups])
    axes.set_ylabel(ylabel)
    axes.set_ylim(0, 105 if percent else None)
    axes.set_title(title)
    axes.legend(fontsize=8)
    return _save(figure, path)


def tactic_style_boxes(values: Mapping[str, Mapping[str, np.ndarray]], names: Sequence[str], path: Path, title: str) -> Path:
    """Figure 12: per tactic, a box per style parameter over repeated translations.

    ``values[tactic]`` maps to an array (translations x parameters).
    """
    tactics = list(values)
    cols = min(3, len(tactics))
    rows = math.ceil(len(tactics) / cols)
    figure = _figure(4.2 * cols, 3.0 * rows)
    for k, tactic in enumerate(tactics):
        axes = figure.add_subplot(rows, cols, k + 1)
        data = np.asarray(values[tactic])
        axes.boxplot([data[:, i] for i in range(data.shape[1])], widths=0.6)
        axes.axhline(0.5, color="grey", linewidth=0.8, linestyle="--")
        axes.set_xticks(range(1, len(names) + 1), names, rotation=70, fontsize=7)
        axes.set_ylim(-0.05, 1.05)
        axes.set_title(f"{tactic} ({data.shape[0]})", fontsize=9)
    figure.suptitle(title)
    return _save(figure, path)


def _panels(rows: Sequence[Mapping[str, Any]]):
    """A figure with one panel per parameter (up to 3 a row), and each panel's rows sorted by value."""
    params = list(dict.fromkeys(r["parameter"] for r in rows))
    cols = min(3, len(params))
    nrows = math.ceil(len(params) / cols)
    figure = _figure(3.4 * cols, 2.6 * nrows)
    panels = []
    for k, name in enumerate(params):
        own = sorted((r for r in rows if r["parameter"] == name), key=lambda r: r["value"])
        panels.append((figure.add_subplot(nrows, cols, k + 1), name, own))
    return figure, panels


def indicator_panels(rows: Sequence[Mapping[str, Any]], path: Path, title: str) -> Path:
    """Table 3 as bars: one panel per parameter, its indicator at each setting with std over seeds."""
    figure, panels = _panels(rows)
    for axes, name, own in panels:
        axes.bar([f"{r['value']:g}" for r in own], [r["mean"] for r in own], yerr=[r["std"] for r in own], capsize=3)
        unit = f" ({own[0]['unit']})" if own[0]["unit"] else ""
        axes.set_title(name, fontsize=9)
        axes.set_ylabel(f"{own[0]['indicator']}{unit}", fontsize=8)
    figure.suptitle(title)
    return _save(figure, path)


def combination_bars(rows: Sequence[Mapping[str, Any]], path: Path, title: str) -> Path:
    """Table 11 as bars: success rate per combination set."""
    figure = _figure(max(4.0, 1.3 * len(rows) + 1), 3.2)
    axes = figure.add_subplot()
    axes.bar([r["set"] for r in rows], [100 * r["success_mean"] for r in rows],
             yerr=[100 * r["success_std"] for r in rows], capsize=3)
    axes.set_ylim(0, 105)
    axes.set_ylabel("success rate (%)")
    axes.set_title(title)
    return _save(figure, path)


def normalised_heatmap(
    rows: Sequence[Mapping[str, Any]], label: str, metrics: Sequence[str], path: Path, title: str
) -> Path:
    """Table 12 as a heatmap: metrics min-max normalised per column, cells annotated with the raw means."""
    data = np.array([[float(r[m]) for m in metrics] for r in rows], dtype=np.float64)
    low, high = data.min(axis=0), data.max(axis=0)
    spread = np.where(high > low, high - low, 1.0)
    norm = np.where(high > low, (data - low) / spread, 0.5)
    figure = _figure(0.75 * len(metrics) + 2.5, 0.3 * len(rows) + 1.6)
    axes = figure.add_subplot()
    image = axes.imshow(norm, aspect="auto", cmap="viridis", vmin=0, vmax=1)
    for i in range(data.shape[0]):
        for j in range(data.shape[1]):
            axes.text(j, i, f"{data[i, j]:.2g}", ha="center", va="center", fontsize=6,
                      color="white" if norm[i, j] < 0.5 else "black")
    axes.set_xticks(range(len(metrics)), metrics, rotation=60, fontsize=7)
    axes.set_yticks(range(len(rows)), [str(r[label]) for r in rows], fontsize=7)
    figure.colorbar(image, ax=axes, label="normalised")
    axes.set_title(title)
    return _save(figure, path)


def sweep_lines(rows: Sequence[Mapping[str, Any]], path: Path, title: str) -> Path:
    """Figure 13: each swept parameter's indicator against its value, std over seeds shaded."""
    figure, panels = _panels(rows)
    for axes, name, own in panels:
        x = np.array([r["value"] for r in own])
        mean = np.array([r["mean"] for r in own])
        std = np.array([r["std"] for r in own])
        axes.plot(x, mean, marker="o", markersize=3)
        axes.fill_between(x, mean - std, mean + std, alpha=0.25)
        axes.set_xlabel(f"{name} style parameter", fontsize=8)
        axes.set_ylabel(own[0]["indicator"], fontsize=8)
    figure.suptitle(title)
    return _save(figure, path)


def tactic_bars(rows: Sequence[Mapping[str, Any]], metrics: Sequence[str], path: Path, title: str) -> Path:
    """Figure 5: normalised in-game metrics, bars per metric, one per tactic (one panel per translator)."""
    translators = list(dict.fromkeys(r["translator"] for r in rows))
    figure = _figure(max(6.0, 0.9 * len(metrics) + 2), 2.8 * len(translators) + 0.4)
    for k, translator in enumerate(translators):
        own = [r for r in rows if r["translator"] == translator]
        axes = figure.add_subplot(len(translators), 1, k + 1)
        width = 0.8 / max(1, len(own))
        for j, row in enumerate(own):
            x = np.arange(len(metrics)) + (j - (len(own) - 1) / 2) * width
            axes.bar(x, [row[f"{m}_norm"] for m in metrics], width, label=row["tactic"])
        axes.set_xticks(range(len(metrics)), metrics, fontsize=8)
        axes.set_ylim(0, 1.05)
        axes.set_title(translator, fontsize=9)
        axes.legend(fontsize=7, ncol=3)
    figure.suptitle(title)
    return _save(figure, path)


def tactic_radar(rows: Sequence[Mapping[str, Any]], metrics: Sequence[str], path: Path, title: str) -> Path:
    """Figure 5 as radar charts: one polygon per tactic over the normalised metrics."""
    translators = list(dict.fromkeys(r["translator"] for r in rows))
    figure = _figure(4.2 * len(translators), 4.4)
    angles = np.linspace(0, 2 * np.pi, len(metrics), endpoint=False)
    closed = np.append(angles, angles[0])
    for k, translator in enumerate(translators):
        axes = figure.add_subplot(1, len(translators), k + 1, projection="polar")
        for row in (r for r in rows if r["translator"] == translator):
            values = [row[f"{m}_norm"] for m in metrics]
            axes.plot(closed, values + values[:1], linewidth=1.2, label=row["tactic"])
            axes.fill(closed, values + values[:1], alpha=0.08)
        axes.set_xticks(angles, metrics, fontsize=7)
        axes.set_ylim(0, 1)
        axes.set_title(translator, fontsize=9)
        axes.legend(fontsize=6, loc="lower right", bbox_to_anchor=(1.25, -0.1))
    figure.suptitle(title)
    return _save(figure, path)
