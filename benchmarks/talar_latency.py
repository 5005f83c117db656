"""TALAR translation latency on CPU and alignment accuracy of the shipped models.

    .venv/bin/python benchmarks/talar_latency.py [--repeats 3] [--threads 1]

Latency is one instruction per call through ``make_translator("talar", ...)``
(tokenise, frozen encoder, heads, degree table), warm, over each scenario's
held-out instructions. Alignment accuracy is the exact match of the
translated style with the labelled style on the split recorded in each model
file (test = 20% of Normal/Long/Short/Inference + all Unseen). The last line is
``RESULT talar_ms_per_instruction <ms>`` (median over all scenarios).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from lcmsp.instructions import TYPES, low_level_scenarios, load_instructions, split  # noqa: E402
from lcmsp.translator import make_translator  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="TALAR latency and alignment accuracy")
    parser.add_argument("--repeats", type=int, default=3, help="timed passes over the test instructions")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)

    all_ms: list[float] = []
    print(f"torch {torch.__version__}, {args.threads} CPU thread(s)")
    print(f"{'scenario':<20}{'load s':>8}{'n':>6}{'median ms':>11}{'p90 ms':>9}{'batch ms/instr':>16}")
    accuracy_rows = []
    for scenario in low_level_scenarios():
        start = time.perf_counter()
        translator = make_translator("talar", scenario=scenario)
        load_s = time.perf_counter() - start
        meta = translator.model.meta
        records = load_instructions(scenario)
        test = split(records, meta["train_fraction"], meta["val_fraction"], meta["split_seed"]).test
        texts = [r.text for r in test]
        translator.translate(scenario, texts[0])  # warm-up
        times = []
        translations = []
        for _ in range(args.repeats):
            translations = []
            for text in texts:
                t0 = time.perf_counter()
                translations.append(translator.translate(scenario, text))
                times.append((time.perf_counter() - t0) * 1000)
        t0 = time.perf_counter()
        translator.translate_many(scenario, texts)
        batch_ms = (time.perf_counter() - t0) * 1000 / len(texts)
        all_ms.extend(times)
        print(f"{scenario:<20}{load_s:>8.2f}{len(texts):>6}{statistics.median(times):>11.2f}"
              f"{float(np.percentile(times, 90)):>9.2f}{batch_ms:>16.2f}")
        hits = {kind: [] for kind in TYPES}
        for record, translation in zip(test, translations):
            hits[record.type].append(bool(np.array_equal(translation.style, record.style())))
        accuracy_rows.append((scenario, hits))

    print("\nalignment accuracy (exact style match) on held-out instructions, shipped models")
    print(f"{'scenario':<20}" + "".join(f"{kind:>14}" for kind in TYPES) + f"{'total':>14}")
    for scenario, hits in accuracy_rows:
        cells = [f"{np.mean(h):.3f} ({len(h)})" if h else "-" for h in hits.values()]
        everything = [x for h in hits.values() for x in h]
        print(f"{scenario:<20}" + "".join(f"{c:>14}" for c in cells) + f"{np.mean(everything):>8.3f} ({len(everything)})")
    print(f"RESULT talar_ms_per_instruction {statistics.median(all_ms):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
