"""DTP translation latency per instruction: cache miss against a loopback server, and cache hit.

The loopback server answers at once with a realistic reply (reasoning and a
JSON table), so the miss figure is this package's own overhead plus one local
HTTP round trip; a real LLM adds its generation time (seconds, paper
section 6) on top. A hit makes no request at all.

    .venv/bin/python benchmarks/dtp_latency.py [--scenario grf-5v5] [--instructions 20] [--hits 5]

Ends with ``RESULT dtp_cache_hit_ms <median ms>``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time

from envs.styles import get_spec
from lcmsp.dtp.parsing import parse_answer
from lcmsp.dtp.prompts import build_messages
from lcmsp.dtp.translator import DTPTranslator
from lcmsp.llm.loopback import LoopbackLLMServer
from lcmsp.translator import style_to_degrees

_INSTRUCTIONS = (
    "Park the bus", "All-out attack", "Counter-attack quickly", "Keep possession", "Press high up the pitch",
    "Play wide and cross", "Stay compact", "Shoot from distance", "Dribble past them", "Sit deep and wait",
)


def _canned_reply(body: dict, scenario: str) -> str:
    """A reply in the shape real models give: a few lines of reasoning, then a fenced table."""
    spec = get_spec(scenario)
    seed = sum(map(ord, body["messages"][-1]["content"][-60:]))
    style = spec.neutral()
    for i, param in enumerate(spec.float_params):
        style[spec.index(param.name)] = ((seed + 3 * i) % 11) / 10
    table = style_to_degrees(spec, style)
    reasoning = "\n".join(f"- {key}: chosen from the instruction's emphasis." for key in table)
    return f"Let me reason about each style.\n{reasoning}\n\n```json\n{json.dumps(table)}\n```"


def _summary(name: str, samples_ms: list[float]) -> str:
    ordered = sorted(samples_ms)
    p95 = ordered[min(len(ordered) - 1, int(0.95 * len(ordered)))]
    return (f"{name:<28} n={len(samples_ms):<4} median {statistics.median(samples_ms):8.3f} ms   "
            f"mean {statistics.fmean(samples_ms):8.3f} ms   p95 {p95:8.3f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="grf-5v5")
    parser.add_argument("--instructions", type=int, default=20, help="distinct instructions (each one miss)")
    parser.add_argument("--hits", type=int, default=5, help="repeats of each instruction from the cache")
    args = parser.parse_args()
    spec = get_spec(args.scenario)
    instructions = [f"{_INSTRUCTIONS[i % len(_INSTRUCTIONS)]} (variant {i})" for i in range(args.instructions)]

    build_ms, parse_ms = [], []
    for instruction in instructions:
        start = time.perf_counter()
        messages = build_messages(spec, instruction)
        build_ms.append((time.perf_counter() - start) * 1000)
        reply = _canned_reply({"messages": messages}, args.scenario)
        start = time.perf_counter()
        parse_answer(spec, reply)
        parse_ms.append((time.perf_counter() - start) * 1000)

    miss_ms, hit_ms = [], []
    with LoopbackLLMServer(lambda body: _canned_reply(body, args.scenario)) as server, \
            tempfile.TemporaryDirectory() as cache_dir:
        translator = DTPTranslator.from_options(
            args.scenario, llm=f"openai:bench-model@{server.base_url},retries=0", cache_dir=cache_dir
        )
        translator.translate(args.scenario, "warm-up instruction")  # first connection, imports
        for instruction in instructions:
            start = time.perf_counter()
            translator.translate(args.scenario, instruction)
            miss_ms.append((time.perf_counter() - start) * 1000)
            assert not translator.last_from_cache
        requests_after_misses = len(server.requests)
        for _ in range(args.hits):
            for instruction in instructions:
                start = time.perf_counter()
                translator.translate(args.scenario, instruction)
                hit_ms.append((time.perf_counter() - start) * 1000)
                assert translator.last_from_cache
        assert len(server.requests) == requests_after_misses, "a cache hit sent a request"

    prompt_chars = len(build_messages(spec, instructions[0])[1]["content"])
    print(f"scenario {args.scenario}, prompt {prompt_chars} characters, loopback OpenAI-compatible server")
    print(_summary("build prompt", build_ms))
    print(_summary("parse answer", parse_ms))
    print(_summary("translate, cache miss", miss_ms))
    print(_summary("translate, cache hit", hit_ms))
    print(f"RESULT dtp_cache_hit_ms {statistics.median(hit_ms):.3f}")


if __name__ == "__main__":
    main()
