"""The instruction datasets, their loader and split, and the LLM-driven generator."""

from __future__ import annotations

import json
import re
from collections import Counter
from contextlib import contextmanager

import numpy as np
import pytest

from envs.styles import get_spec
from lcmsp.instructions import (
    TACTICS, combination_sets, low_level_scenarios, TYPES, UNSEEN, Instruction, load_instructions, normalise_text,
    split, validate_target, write_instructions,
)
from lcmsp.instructions.generator import (
    GeneratorConfig, InstructionGenerator, enumerate_targets, parse_lines, translator_checker,
)
from lcmsp.llm.loopback import LoopbackLLMServer
from lcmsp.llm.spec import make_client
from lcmsp.translator import Translation


@pytest.mark.parametrize("scenario", low_level_scenarios())
def test_each_type_has_at_least_30_labelled_instructions(scenario):
    records = load_instructions(scenario)
    counts = Counter(r.type for r in records)
    assert {kind: counts[kind] >= 30 for kind in TYPES} == {kind: True for kind in TYPES}, counts
    spec = get_spec(scenario)
    for record in records:
        style = record.style()  # full vector, untargeted parameters neutral
        assert style.shape == (spec.dim,)
        for name in spec.names:
            if name not in record.target:
                assert style[spec.index(name)] == spec.neutral()[spec.index(name)]
    assert {r.set for r in records} == set(combination_sets(scenario))


@pytest.mark.parametrize("scenario", low_level_scenarios())
def test_unseen_targets_are_held_out_and_types_differ_in_length(scenario):
    records = load_instructions(scenario)
    unseen = {r.target_key for r in records if r.type == UNSEEN}
    assert 2 <= len(unseen) <= 4
    assert not any(r.target_key in unseen for r in records if r.type != UNSEEN)
    words = {kind: np.mean([len(r.text.split()) for r in records if r.type == kind]) for kind in ("short", "normal", "long")}
    assert words["short"] < words["normal"] < words["long"]
    assert len({normalise_text(r.text) for r in records}) == len(records)


def test_5v5_has_30_instructions_per_tactic():
    records = load_instructions("grf-5v5")
    assert Counter(r.tactic for r in records) == {tactic: 30 for tactic in TACTICS}
    with pytest.raises(ValueError, match="tactic"):
        records[0].style()


def test_loader_names_the_bad_line(tmp_path):
    good = load_instructions("highway")[:2]
    path = tmp_path / "bad.jsonl"
    write_instructions(path, good)
    with path.open("a") as handle:
        handle.write(json.dumps({"id": "x", "text": "go", "type": "normal", "set": "set-1", "target": {"speed": 0.7}}) + "\n")
    with pytest.raises(ValueError, match=r"bad.jsonl:3: .*'speed' = 0.7 must be 0 or 1"):
        load_instructions("highway", path=path)
    with pytest.raises(ValueError, match="no instruction file"):
        load_instructions("highway", path=tmp_path / "none.jsonl")
    with pytest.raises(ValueError, match="unknown instruction type 'weird'"):
        load_instructions("highway", types=["weird"])


def test_validate_target_rejects_labels_outside_the_set():
    assert validate_target("highway", "set-1", {"speed": 1, "change_lane": 0}) == {"speed": 1.0, "change_lane": 0.0}
    with pytest.raises(ValueError, match="outside set 'set-1'"):
        validate_target("highway", "set-1", {"speed": 1, "lane_left": 1})
    with pytest.raises(ValueError, match="exclusive group 'area_x'"):
        validate_target("grf-single-player", "navigate", {"area_x_front": 1, "area_x_back": 1})
    with pytest.raises(ValueError, match="unknown style parameter 'sped'"):
        validate_target("highway", "set-1", {"sped": 1})
    with pytest.raises(ValueError, match="non-empty"):
        validate_target("highway", "set-1", {})


def test_split_follows_the_paper_and_is_seeded():
    records = load_instructions("grf-single-player")
    parts = split(records, seed=3)
    again = split(records, seed=3)
    other = split(records, seed=4)
    ids = lambda rs: [r.id for r in rs]  # noqa: E731
    assert ids(parts.train) == ids(again.train) and ids(parts.test) == ids(again.test)
    assert ids(parts.train) != ids(other.train)
    everything = ids(parts.train) + ids(parts.val) + ids(parts.test)
    assert sorted(everything) == sorted(ids(records))  # disjoint and complete
    assert all(r.type != UNSEEN for r in parts.train + parts.val)
    for kind in ("normal", "long", "short", "inference"):
        n = sum(r.type == kind for r in records)
        n_fit = sum(r.type == kind for r in parts.train + parts.val)
        assert n_fit == round(0.8 * n)


# ------------------------------------------------------------------ generator
@contextmanager
def canned_llm(answers, fail_first=()):
    """A real client of the loopback LLM server, which answers ``answers`` in order (no LLM can run here).

    ``fail_first`` are HTTP statuses for the first requests; the server records every request it got.
    """
    queue = list(answers)
    with LoopbackLLMServer(lambda body: queue.pop(0)) as server:
        server.fail_next = list(fail_first)
        yield make_client(f"openai:canned@{server.base_url},retries=0"), server


def _sent(server, index):
    return server.requests[index].body["messages"]


def test_enumerate_targets_traverses_the_combination_set():
    targets = enumerate_targets("grf-single-player", "navigate")
    assert len(targets) == 4 * 4 * 3 - 1  # (3 options + none)^2 x (2 + none), minus all-none: appendix C's 47
    spec = get_spec("highway")
    for target in enumerate_targets("highway", "set-2"):
        validate_target("highway", "set-2", target)
        assert set(target) <= {"speed", *spec.group_of("lane_left").options}


def test_parse_lines_reads_numbered_and_bulleted_answers():
    assert parse_lines('Sure:\n1. "Go fast."\n2) Speed up now\n- Hurry') == ["Go fast.", "Speed up now", "Hurry"]
    assert parse_lines("Go fast\n\nHurry up") == ["Go fast", "Hurry up"]


def test_generator_dedups_checks_form_and_labels():
    existing = load_instructions("highway")
    answer = "\n".join([
        "1. Keep your foot down and stay in the leftmost lane the whole way.",
        f"2. {existing[0].text.upper()}",  # a repeat of the dataset, only in case
        "3. Go.",  # too short for a Normal instruction
        "4. Race along the left lane as quickly as the car will go.",
        "5. Race along the left lane as quickly as the car will go!",  # a repeat within the batch
    ])
    with canned_llm([answer]) as (client, server):
        generator = InstructionGenerator(client, "highway", existing, GeneratorConfig(per_target=5, max_calls=1))
        report = generator.generate("normal", "set-2", {"speed": 1, "lane_left": 1})
    assert [r.text for r in report.accepted] == [
        "Keep your foot down and stay in the leftmost lane the whole way.",
        "Race along the left lane as quickly as the car will go.",
    ]
    assert report.rejected == {"duplicate": 2, "length": 1}
    assert all(r.target == {"speed": 1.0, "lane_left": 1.0} and r.type == "normal" for r in report.accepted)
    prompt = _sent(server, 0)[0]["content"]
    assert "drive at the top speed" in prompt and "stay in the leftmost lane" in prompt
    assert len(generator.records) == len(existing) + 2
    with pytest.raises(ValueError, match="outside set"):
        generator.generate("normal", "set-1", {"lane_left": 1})
    unseen_target = next(r.target for r in existing if r.type == UNSEEN)
    with pytest.raises(ValueError, match="held out as unseen"):
        generator.generate("short", next(r.set for r in existing if r.type == UNSEEN), unseen_target)


def test_generator_label_check_drops_disagreeing_instructions_and_retries_llm_errors():
    class KeywordTranslator:
        """A stand-in second opinion: reads 'left' and 'fast'."""

        def translate(self, scenario, text):
            spec = get_spec(scenario)
            style = spec.neutral()
            if "fast" in text:
                style[spec.index("speed")] = 1.0
            if "left" in text:
                style[spec.index("lane_left")] = 1.0
            return Translation(scenario, text, style, {}, "keywords")

    with canned_llm(["1. Stay left and drive fast.\n2. Stay right and drive fast."], fail_first=[503]) as (client, server):
        generator = InstructionGenerator(client, "highway", load_instructions("highway"),
                                         GeneratorConfig(per_target=2, max_calls=2), translator_checker(KeywordTranslator()))
        report = generator.generate("short", "set-2", {"speed": 1, "lane_left": 1})
    assert len(server.requests) == 2  # the failed call was made again
    assert [r.text for r in report.accepted] == ["Stay left and drive fast."]
    assert report.rejected == {"label check": 1} and report.calls == 2


def test_generator_writes_tactics_for_5v5(tmp_path):
    with canned_llm(["1. Keep everyone behind the ball and defend the box.\n2. Sit deep, block shots, never push up."]) as (client, _):
        generator = InstructionGenerator(client, "grf-5v5", load_instructions("grf-5v5"), GeneratorConfig(per_target=2))
        report = generator.generate_tactic("park_the_bus")
    assert [r.tactic for r in report.accepted] == ["park_the_bus", "park_the_bus"]
    path = tmp_path / "more.jsonl"
    write_instructions(path, generator.records)
    assert len(load_instructions("grf-5v5", path=path)) == 182
    assert isinstance(report.accepted[0], Instruction)


# ------------------------------------------------------------- corpus scale
# Paper Section 5 / Table 8 sizes, and the number of distinct targets the three
# combination sets give when every combination is traversed (counted by hand:
# highway 8 + 9 + 8 after removing the speed-only and lane-only targets the sets
# share; single-player 47 navigate + 6 shot; two-player 15 + 8).
PAPER_SIZES = {"highway": 810, "grf-single-player": 1760, "grf-two-player": 620}
DISTINCT_TARGETS = {"highway": 25, "grf-single-player": 53, "grf-two-player": 23}
SEEN_TYPES = ("normal", "long", "short", "inference")
# Words per instruction in the shipped corpus (a few early Long ones have 14-17 words).
WORDS = {"short": (1, 8), "normal": (4, 30), "long": (14, 90), "inference": (4, 60), "unseen": (1, 90)}


@pytest.fixture(scope="module")
def corpus():
    return {scenario: load_instructions(scenario) for scenario in low_level_scenarios()}


@pytest.mark.parametrize("scenario", low_level_scenarios())
def test_corpus_covers_every_target_at_the_paper_scale(corpus, scenario):
    records = corpus[scenario]
    assert len(records) >= PAPER_SIZES[scenario]
    by_target: dict = {}
    for record in records:
        by_target.setdefault(record.target_key, Counter())[record.type] += 1
    enumerated = {tuple(sorted(t.items())) for s in combination_sets(scenario) for t in enumerate_targets(scenario, s)}
    assert len(enumerated) == DISTINCT_TARGETS[scenario]
    assert set(by_target) == enumerated  # every target of every set, and nothing else
    for key, counts in by_target.items():
        if counts[UNSEEN]:
            assert counts[UNSEEN] >= 30 and set(counts) == {UNSEEN}, (key, counts)
        else:
            assert all(counts[kind] >= 10 for kind in SEEN_TYPES), (key, counts)


@pytest.mark.parametrize("scenario", low_level_scenarios())
def test_labels_set_only_meta_behaviours_of_their_set(corpus, scenario):
    spec = get_spec(scenario)
    for record in corpus[scenario]:
        behaviours = {name if name in {p.name for p in spec.float_params} else spec.group_of(name).name
                      for name in record.target}
        assert behaviours <= set(combination_sets(scenario)[record.set]), record.id


@pytest.mark.parametrize("scenario", low_level_scenarios())
def test_no_two_instructions_differ_only_in_case_punctuation_or_spacing(corpus, scenario):
    # Stricter than the loader's normalisation: apostrophes and hyphens vanish too ("don't" == "dont").
    squash = [re.sub(r"[^a-z0-9]+", "", r.text.lower()) for r in corpus[scenario]]
    repeated = [text for text, n in Counter(squash).items() if n > 1]
    assert repeated == []


@pytest.mark.parametrize("scenario", low_level_scenarios())
def test_types_keep_their_lengths(corpus, scenario):
    for record in corpus[scenario]:
        low, high = WORDS[record.type]
        assert low <= len(record.text.split()) <= high, (record.id, record.text)


@pytest.mark.parametrize("scenario", low_level_scenarios())
def test_corpus_reads_like_users_write(corpus, scenario):
    records = corpus[scenario]
    shorts = [r.text for r in records if r.type == "short"]
    assert sum(text[0].islower() for text in shorts) >= 0.1 * len(shorts)  # typed in a hurry
    texts = [r.text.lower() for r in records]
    negations = sum(bool(re.search(r"\b(don't|dont|never|not|no)\b", t)) for t in texts)
    second_person = sum(bool(re.search(r"\byou\b|\byour\b", t)) for t in texts)
    first_person = sum(bool(re.search(r"\b(we|our|us|i|my)\b", t)) for t in texts)
    assert min(negations, second_person, first_person) >= 0.05 * len(texts)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("scenario", low_level_scenarios())
def test_no_unseen_style_reaches_talars_training_part(corpus, scenario, seed):
    records = corpus[scenario]
    unseen = {r.target_key for r in records if r.type == UNSEEN}
    parts = split(records, 0.8, 0.15, seed)
    assert len(unseen) == 3
    assert not [r.id for r in parts.train + parts.val if r.target_key in unseen]
    assert {r.target_key for r in parts.test} >= unseen
