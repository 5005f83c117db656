"""TALAR translation latency on CPU and alignment accuracy of the shipped models.

    .venv/bin/python benchmarks/talar_latency.py [--repeats 3] [--threads 1]

Latency is one instruction per call through ``make_translator("talar", ...)``
(tokenise, the shipped encoder with its adapters merged, heads, degree table), warm, over each scenario's
held-out instructions. A second table times the shipped encoder against the packaged encoder at full
depth (every block, no adapters) on the same instructions, alternating calls, so
the ratio holds however busy the machine is. Alignment accuracy is the exact match of the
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

from baselines.talar.encoder import EncoderConfig, SentenceEncoder  # noqa: E402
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
    depth_rows = []
    full_depth = None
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
        if full_depth is None:
            full_depth = SentenceEncoder(EncoderConfig(pooling=translator.encoder.config.pooling))
        depth_rows.append((scenario, translator.encoder.depth, *interleaved(translator.encoder, full_depth, texts[:100])))
        hits = {kind: [] for kind in TYPES}
        for record, translation in zip(test, translations):
            hits[record.type].append(bool(np.array_equal(translation.style, record.style())))
        accuracy_rows.append((scenario, hits))

    print(f"\nencoder alone, alternating calls: shipped vs the packaged encoder at full depth ({full_depth.depth} blocks)")
    print(f"{'scenario':<20}{'blocks':>8}{'shipped ms':>12}{'full ms':>10}{'ratio':>8}")
    for scenario, blocks, shipped_ms, full_ms in depth_rows:
        print(f"{scenario:<20}{blocks:>8}{shipped_ms:>12.2f}{full_ms:>10.2f}{shipped_ms / full_ms:>8.2f}")

    print("\nalignment accuracy (exact style match) on held-out instructions, shipped models")
    print(f"{'scenario':<20}" + "".join(f"{kind:>14}" for kind in TYPES) + f"{'total':>14}")
    for scenario, hits in accuracy_rows:
        cells = [f"{np.mean(h):.3f} ({len(h)})" if h else "-" for h in hits.values()]
        everything = [x for h in hits.values() for x in h]
        print(f"{scenario:<20}" + "".join(f"{c:>14}" for c in cells) + f"{np.mean(everything):>8.3f} ({len(everything)})")
    print(f"RESULT talar_ms_per_instruction {statistics.median(all_ms):.2f}")
    return 0


def interleaved(first: SentenceEncoder, second: SentenceEncoder, texts: list[str]) -> tuple[float, float]:
    """Median ms per single-instruction encode of each encoder, their calls alternating text by text."""
    times: tuple[list[float], list[float]] = ([], [])
    for text in texts:
        for encoder, bucket in zip((first, second), times):
            t0 = time.perf_counter()
            encoder.encode([text])
            bucket.append((time.perf_counter() - t0) * 1000)
    return statistics.median(times[0]), statistics.median(times[1])


if __name__ == "__main__":
    sys.exit(main())
