"""The report folder: raw results in, CSV / JSON tables, PNG plots and a Markdown summary out.

Layout of a report folder::

    summary.md                 the summary, embedding the tables and plots
    tables/NAME.csv, NAME.json one file pair per table
    plots/NAME.png             one file per figure
    raw/config.json            what was run (command, scenario, policy, seeds, ...)
    raw/translations.jsonl     one TranslationRecord per line
    raw/episodes.jsonl         one EpisodeRecord per line
    replays/                   replays, when asked for

Every table is computed from ``raw/`` only, so :func:`write_report` on a
saved folder regenerates the same report without playing an episode.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from envs.styles import get_spec
from lcmsp.evaluation import alignment, controllability, execution, plots, style_eval
from lcmsp.evaluation.alignment import TranslationRecord
from lcmsp.evaluation.episodes import EpisodeRecord
from lcmsp.evaluation.metrics import TACTIC_METRICS

RAW, TABLES, PLOTS = "raw", "tables", "plots"
SUMMARY = "summary.md"


@dataclass
class Results:
    """Everything a study produced: its config and its raw records."""

    config: dict[str, Any]
    translations: list[TranslationRecord] = field(default_factory=list)
    episodes: list[EpisodeRecord] = field(default_factory=list)

    @property
    def seeds(self) -> list[int]:
        return [int(s) for s in self.config.get("seeds", [])]


def save_results(folder: str | Path, results: Results) -> Path:
    """Write ``raw/`` of a report folder."""
    raw = Path(folder) / RAW
    raw.mkdir(parents=True, exist_ok=True)
    (raw / "config.json").write_text(json.dumps(results.config, indent=2, default=str) + "\n", encoding="utf-8")
    _write_jsonl(raw / "translations.jsonl", [r.to_json() for r in results.translations])
    _write_jsonl(raw / "episodes.jsonl", [r.to_json() for r in results.episodes])
    return raw


def load_results(folder: str | Path) -> Results:
    """Read ``raw/`` of a report folder; raises naming the missing or bad file."""
    raw = Path(folder) / RAW
    config_path = raw / "config.json"
    if not config_path.is_file():
        raise ValueError(f"{folder} holds no saved results: {config_path} is missing")
    try:
        config = json.loads(config_path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise ValueError(f"{config_path} is not JSON ({error.msg})") from None
    translations = [TranslationRecord.from_json(d) for d in _read_jsonl(raw / "translations.jsonl")]
    episodes = [EpisodeRecord.from_json(d) for d in _read_jsonl(raw / "episodes.jsonl")]
    return Results(config, translations, episodes)


def _write_jsonl(path: Path, items: Sequence[Mapping[str, Any]]) -> None:
    with path.open("w", encoding="utf-8") as handle:
        for item in items:
            handle.write(json.dumps(item, ensure_ascii=False) + "\n")


def _read_jsonl(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    items = []
    with path.open(encoding="utf-8") as handle:
        for number, line in enumerate(handle, 1):
            if line.strip():
                try:
                    items.append(json.loads(line))
                except json.JSONDecodeError as error:
                    raise ValueError(f"{path}:{number}: not JSON ({error.msg})") from None
    return items


# ------------------------------------------------------------------ tables
@dataclass
class Table:
    """One table of the report, with how its Markdown form shows each column."""

    name: str
    title: str
    description: str
    rows: list[dict[str, Any]]
    shown: dict[str, Callable[[dict], str]]
    """Markdown column header -> formatter of a row."""
    plot: str | None = None

    def write(self, folder: Path) -> list[Path]:
        tables = folder / TABLES
        tables.mkdir(parents=True, exist_ok=True)
        columns = list(dict.fromkeys(key for row in self.rows for key in row))
        csv_path = tables / f"{self.name}.csv"
        with csv_path.open("w", newline="", encoding="utf-8") as handle:
            writer = csv.DictWriter(handle, fieldnames=columns)
            writer.writeheader()
            writer.writerows(self.rows)
        json_path = tables / f"{self.name}.json"
        payload = {"name": self.name, "title": self.title, "description": self.description, "columns": columns,
                   "rows": self.rows}
        json_path.write_text(json.dumps(payload, indent=2, default=_jsonable) + "\n", encoding="utf-8")
        return [csv_path, json_path]

    def markdown(self) -> str:
        headers = list(self.shown)
        lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
        for row in self.rows:
            lines.append("| " + " | ".join(self.shown[h](row) for h in headers) + " |")
        return "\n".join(lines)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _pct(mean: str, std: str | None = None) -> Callable[[dict], str]:
    if std is None:
        return lambda row: f"{100 * row[mean]:.1f}%"
    return lambda row: f"{100 * row[mean]:.1f}% ± {100 * row[std]:.1f}%"


def _num(key: str, std: str | None = None, digits: int = 3) -> Callable[[dict], str]:
    if std is None:
        return lambda row: f"{row[key]:.{digits}g}" if isinstance(row[key], float) else str(row[key])
    return lambda row: f"{row[key]:.{digits}g} ± {row[std]:.{digits}g}"


def _col(key: str) -> Callable[[dict], str]:
    return lambda row: str(row[key])


def build_tables(results: Results) -> list[Table]:
    """Every table the raw results support, in report order."""
    tables: list[Table] = []
    translations, episodes, seeds = results.translations, results.episodes, results.seeds
    align = alignment.alignment_rows(translations)
    exe = execution.execution_rows(translations, episodes, seeds) if episodes else []
    if align and exe:
        tables.append(_table2(align, exe))
    if align:
        tables.append(Table(
            "alignment", "Alignment accuracy (Table 2, Figure 11)",
            "Exact: the translated style equals the label's full style (unspecified parameters neutral). Level: Float "
            "parameters in the label's band (<0.25, 0.25-0.75, >0.75), options exact. Mean ± std over translation repeats.",
            align, {"translator": _col("translator"), "type": _col("type"), "instructions": _col("instructions"),
                    "exact match": _pct("exact_mean", "exact_std"), "level match": _pct("level_mean", "level_std"),
                    "failed": _col("failed")}, plot="alignment"))
        tables.append(Table(
            "alignment_by_key", "Alignment per degree-table key",
            "Share of labelled translations whose Float parameter (exact value) or option group (all options) matches.",
            alignment.key_rows(translations),
            {"translator": _col("translator"), "key": _col("key"), "match rate": _pct("match_rate")}))
    if exe:
        tables.append(Table(
            "execution", "Execution success (Table 2, Figure 4)",
            "Episodes under the translated style, judged with the Table 10 criteria of the instruction's label. "
            "Mean ± std over seeds of the per-seed success rate; untranslated instructions count as failures.",
            exe, {"translator": _col("translator"), "type": _col("type"), "instructions": _col("instructions"),
                  "episodes": _col("episodes"), "success": _pct("success_mean", "success_std"),
                  "seeds": _col("seeds")}, plot="execution"))
        tables.append(Table(
            "execution_by_behaviour", "Execution per targeted meta-behaviour",
            "Share of execution episodes in which each targeted style parameter met its own criterion.",
            execution.behaviour_rows(episodes),
            {"translator": _col("translator"), "parameter": _col("parameter"), "episodes": _col("episodes"),
             "met": _pct("met_rate")}))
    tactic_styles = alignment.tactic_style_rows(translations)
    if tactic_styles:
        tables.append(Table(
            "tactic_styles", "Style parameters per tactic (Figure 12)",
            "Distribution of each style parameter over all translations of a tactic's instructions.",
            tactic_styles, {"translator": _col("translator"), "tactic": _col("tactic"), "parameter": _col("parameter"),
                            "mean ± std": _num("mean", "std", 2), "median": _num("median", digits=2),
                            "n": _col("translations")}, plot="tactic_styles"))
    tactic_metrics = execution.tactic_metric_rows(episodes)
    if tactic_metrics:
        shown = {"translator": _col("translator"), "tactic": _col("tactic"), "episodes": _col("episodes")}
        shown.update({name: _num(name) for name in TACTIC_METRICS})
        tables.append(Table(
            "tactic_metrics", "In-game metrics per tactic (Figure 5)",
            "Mean over episodes under the translated styles; *_norm columns are min-max normalised over tactics.",
            tactic_metrics, shown, plot="tactic_bars"))
    indicators = style_eval.indicator_rows(episodes)
    if indicators:
        tables.append(Table(
            "indicators", "Indicator values for target style parameters (Table 3)",
            "The target parameter at each setting, the others drawn at random per episode. Mean ± std over seeds.",
            indicators, {"parameter": _col("parameter"), "indicator": _col("indicator"), "unit": _col("unit"),
                         "setting": _num("value"), "value": _num("mean", "std"), "episodes": _col("episodes")},
            plot="indicators"))
    combos = style_eval.combination_rows(episodes)
    if combos:
        tables.append(Table(
            "combinations", "Success rates per combination set (Table 11)",
            "Every distinct labelled target played at its full style (unspecified parameters neutral), judged with "
            "Table 10. Mean ± std over seeds.",
            combos, {"set": _col("set"), "meta-behaviours": _col("meta_behaviours"), "targets": _col("targets"),
                     "episodes": _col("episodes"), "success": _pct("success_mean", "success_std")},
            plot="combinations"))
        tables.append(Table(
            "combination_targets", "Success per target (Table 11, one level down)",
            "Each distinct target of the sets above, played at its full style. Mean ± std over seeds.",
            style_eval.combination_target_rows(episodes),
            {"set": _col("set"), "target": _col("target"), "episodes": _col("episodes"),
             "success": _pct("success_mean", "success_std")}))
        tables.append(Table(
            "criteria", "Each style's own criterion in the combination episodes",
            "Per targeted parameter and asked value, over every episode that asks for it: how often its Table 10 "
            "criterion was met (mean ± std over seeds; highway's include the no-collision precondition) and its "
            "indicator's mean, and how many of those episodes broke the scenario's precondition (highway: crashed). "
            "A target fails when any of its styles fails: this shows which.",
            style_eval.criterion_rows(episodes),
            {"parameter": _col("parameter"), "asked": _num("value"), "episodes": _col("episodes"),
             "met": _pct("met_mean", "met_std"), "indicator": _col("indicator"),
             "mean": lambda row: "/" if not row["indicator"] else f"{row['indicator_mean']:.3g} {row['unit']}".strip(),
             "precondition broken": lambda row: ("/" if math.isnan(row["precondition_failed"])
                                                 else f"{100 * row['precondition_failed']:.1f}%")}))
    extremes = style_eval.metric_rows(episodes, style_eval.EXTREMES, ("label",))
    if extremes:
        metric_names = _metric_names(extremes)
        shown = {"style": _col("label"), "episodes": _col("episodes")}
        shown.update({name: _num(name) for name in metric_names})
        tables.append(Table(
            "extremes", "In-game metrics with extreme styles (Table 12)",
            "Baseline Float 0.5 with non-exclusive options on; one parameter at 0 or 1, or one option group reduced to "
            "one option. Means over episodes (*_std: std over seeds).",
            extremes, shown, plot="extremes"))
    control = controllability.analyse(episodes)
    if control:
        shown = {"parameter": _col("parameter"), "indicator": _col("indicator"), "paper's direction": _col("direction")}
        for value in sorted({v for r in control for v in r.settings}):
            shown[f"at {value:g}"] = (lambda v: lambda row: (f"{row[f'mean_at_{v:g}']:.3g} ± {row[f'std_at_{v:g}']:.2g}"
                                                             if f"mean_at_{v:g}" in row else "/"))(value)
        shown.update({"Spearman ρ [95% CI]": lambda row: f"{row['rho']:.2f} [{row['rho_low']:.2f}, {row['rho_high']:.2f}]",
                      "difference (needed)": lambda row: f"{row['difference']:.3g} ({row['needed']:.3g})",
                      "responds": lambda row: "yes" if row["responds"] else "no"})
        tables.append(Table(
            "controllability", f"Controllability per style parameter ({controllability.summary_line(control)})",
            "Each parameter at each setting (a Bool option on against its group off), the others drawn at random "
            "per episode. Spearman ρ of setting and indicator over episodes, signed by the paper's direction, with a "
            "bootstrap 95% interval; a parameter responds when the interval is above 0 and the extreme settings "
            "differ by at least the needed gap.",
            [r.row() for r in control], shown))
    sweep = style_eval.sweep_rows(episodes)
    if sweep:
        tables.append(Table(
            "sweep", "Fine-grained adjustment of style parameters (Figure 13)",
            "Each Float parameter swept from 0 to 1, the others at the baseline. Mean ± std over seeds.",
            sweep, {"parameter": _col("parameter"), "value": _num("value"), "indicator": _col("indicator"),
                    "mean ± std": _num("mean", "std")}, plot="sweep"))
    return tables


def _metric_names(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    skip = {"label", "episodes", "param", "value", "steps"}
    return [k for k in rows[0] if not k.endswith("_std") and k not in skip]


def _table2(align: list[dict], exe: list[dict]) -> Table:
    """Table 2: alignment and execution side by side per translator and type."""
    executed = {(r["translator"], r["type"]): r for r in exe}
    rows = []
    for row in align:
        match = executed.get((row["translator"], row["type"]))
        if match is not None:
            rows.append({"translator": row["translator"], "type": row["type"],
                         "alignment_mean": row["exact_mean"], "alignment_std": row["exact_std"],
                         "execution_mean": match["success_mean"], "execution_std": match["success_std"]})
    return Table("table2", "Alignment accuracy and execution success across instruction types (Table 2)",
                 "Alignment: exact match, std over translation repeats. Execution: std over seeds.", rows,
                 {"translator": _col("translator"), "type": _col("type"),
                  "alignment accuracy": _pct("alignment_mean", "alignment_std"),
                  "execution success": _pct("execution_mean", "execution_std")})


# ------------------------------------------------------------------- plots
def _draw(table: Table, results: Results, folder: Path) -> list[Path]:
    """The figure(s) of one table."""
    path = folder / PLOTS / f"{table.plot}.png"
    scenario = results.config.get("scenario", "")
    if table.plot == "alignment":
        return [plots.grouped_bars(table.rows, "exact_mean", "exact_std", path, f"Alignment accuracy, {scenario}",
                                   "exact match (%)")]
    if table.plot == "execution":
        return [plots.grouped_bars(table.rows, "success_mean", "success_std", path, f"Execution success, {scenario}",
                                   "success rate (%)")]
    if table.plot == "tactic_styles":
        drawn = []
        for translator in dict.fromkeys(r.translator for r in results.translations if r.tactic is not None):
            own = [r for r in results.translations if r.translator == translator and r.tactic and r.style is not None]
            values = {t: np.array([r.style for r in own if r.tactic == t]) for t in dict.fromkeys(r.tactic for r in own)}
            drawn.append(plots.tactic_style_boxes(values, get_spec(own[0].scenario).names,
                                                  path.with_name(f"tactic_styles_{translator}.png"),
                                                  f"Style parameters per tactic ({translator})"))
        return drawn
    if table.plot == "tactic_bars":
        return [plots.tactic_bars(table.rows, TACTIC_METRICS, path, "In-game metrics per tactic (normalised)"),
                plots.tactic_radar(table.rows, TACTIC_METRICS, path.with_name("tactic_radar.png"), "Tactics (radar)")]
    if table.plot == "indicators":
        return [plots.indicator_panels(table.rows, path, f"Indicator values, {scenario}")]
    if table.plot == "combinations":
        return [plots.combination_bars(table.rows, path, f"Success per combination set, {scenario}")]
    if table.plot == "extremes":
        return [plots.normalised_heatmap(table.rows, "label", _metric_names(table.rows), path,
                                         f"In-game metrics with extreme styles, {scenario}")]
    if table.plot == "sweep":
        return [plots.sweep_lines(table.rows, path, f"Style parameter sweeps, {scenario}")]
    raise ValueError(f"no figure called {table.plot!r}")


# ----------------------------------------------------------------- summary
def write_report(folder: str | Path) -> list[Path]:
    """(Re)generate tables, plots and ``summary.md`` of a folder from its ``raw/``; returns the files written."""
    folder = Path(folder)
    results = load_results(folder)
    tables = build_tables(results)
    written: list[Path] = []
    sections = []
    for table in tables:
        written += table.write(folder)
        section = [f"## {table.title}", "", table.description, "", table.markdown(), "",
                   f"Files: [`tables/{table.name}.csv`](tables/{table.name}.csv), "
                   f"[`tables/{table.name}.json`](tables/{table.name}.json)"]
        if table.plot:
            for drawn in _draw(table, results, folder):
                written.append(drawn)
                section += ["", f"![{drawn.stem}]({PLOTS}/{drawn.name})"]
        sections.append("\n".join(section))
    replays = sorted((folder / "replays").glob("*")) if (folder / "replays").is_dir() else []
    if replays:
        sections.append("## Replays\n\n" + "\n".join(f"- [`replays/{p.name}`](replays/{p.name})" for p in replays))
    text = "\n\n".join([_header(results)] + sections) + "\n"
    summary = folder / SUMMARY
    summary.write_text(text, encoding="utf-8")
    written.append(summary)
    return written


def _header(results: Results) -> str:
    config = results.config
    lines = [f"# LCMSP evaluation: {config.get('study', '?')} on {config.get('scenario', '?')}", ""]
    fields = [("command", "command"), ("policy", "policy"), ("translators", "translators"), ("llm", "llm"),
              ("seeds", "seeds"), ("episodes per item", "episodes"), ("instruction types", "types"),
              ("max instructions per type", "max_instructions"), ("translation repeats", "repeats"),
              ("max steps per episode", "max_steps"), ("actions", "acting"), ("teacher settings", "teacher_settings"),
              ("opponent", "opponent"), ("workers", "workers"),
              ("replayed", "replay_caption"), ("started", "started"), ("elapsed (s)", "elapsed_s")]
    for label, key in fields:
        if config.get(key) not in (None, "", []):
            value = config[key]
            value = ", ".join(map(str, value)) if isinstance(value, list) else value
            lines.append(f"- {label}: `{value}`")
    failed = sum(r.style is None for r in results.translations)
    lines.append(f"- raw records: {len(results.translations)} translations ({failed} failed), {len(results.episodes)} episodes "
                 f"({sum(r.cut_short for r in results.episodes)} cut short by max steps)")
    if config.get("policy") == "random":
        lines += ["", "> The policy is uniform random over legal actions: these numbers measure the evaluation "
                      "pipeline and the chance level, not a trained multi-style policy."]
    if config.get("policy") == "teacher":
        lines += ["", "> The policy is the scenario's scripted teacher (a rule-based player that reads the "
                      "simulation's state), the one `lcmsp imitate` copies: not a trained multi-style policy."]
    return "\n".join(lines)
