"""The DTP prompt is generated from the style specifications and stays consistent with the parser."""

from __future__ import annotations

import re
from dataclasses import replace

import pytest

from envs.styles import SPECS, get_spec
from lcmsp.dtp.parsing import parse_answer
from lcmsp.dtp.prompts import (
    EXAMPLES,
    PROMPT_VERSION,
    build_messages,
    build_prompt,
    example_table,
    prompt_version,
    repair_messages,
    style_labels,
)
from lcmsp.translator import degree_keys, degrees_to_style

INSTRUCTION = "Keep it tight at the back and hit them on the break."


@pytest.mark.parametrize("scenario", list(SPECS))
def test_prompt_names_every_style_parameter(scenario: str) -> None:
    spec = get_spec(scenario)
    prompt = build_prompt(spec, INSTRUCTION)
    for param in spec.params:
        assert param.name in prompt, f"{scenario}: {param.name} not in the prompt"
        assert param.description in prompt
    for key, label in style_labels(spec).items():
        assert f'{label}, key "{key}"' in prompt
    for group in spec.groups:
        # every option is introduced with its index
        for index, option in enumerate(group.options):
            assert f"{index} = {spec.param(option).description} ({option})" in prompt
    assert prompt.rstrip().endswith(f"Instruction: {INSTRUCTION}\nAnswer:")


@pytest.mark.parametrize("scenario", list(SPECS))
def test_prompt_asks_for_exactly_the_degree_keys(scenario: str) -> None:
    spec = get_spec(scenario)
    prompt = build_prompt(spec, INSTRUCTION)
    asked = re.search(r"with exactly these keys: (.*?)\. Float", prompt).group(1)
    assert asked == ", ".join(f'"{key}"' for key in degree_keys(spec))


@pytest.mark.parametrize("scenario", list(SPECS))
def test_examples_render_complete_valid_tables_the_parser_reads_back(scenario: str) -> None:
    spec = get_spec(scenario)
    assert EXAMPLES[scenario], f"{scenario} has no few-shot example"
    prompt = build_prompt(spec, INSTRUCTION)
    for example in EXAMPLES[scenario]:
        table = example_table(spec, example)
        assert list(table) == degree_keys(spec)
        _, warnings = degrees_to_style(spec, table)
        assert warnings == []
        # the example answer as shown in the prompt is one the parser accepts
        start = prompt.index(example.instruction) + len(example.instruction) + len("\nAnswer:\n")
        shown = prompt[start:prompt.index("```\n", prompt.index("```json", start)) + 3]
        assert parse_answer(spec, shown).degrees == table


def test_example_naming_an_unknown_option_fails_loudly() -> None:
    spec = get_spec("highway")
    bad = replace(EXAMPLES["highway"][1], degrees={"lane_preference": "lane_fast"})
    with pytest.raises(ValueError, match="lane_preference must name one of lane_left"):
        example_table(spec, bad)


def test_version_changes_with_the_spec_version() -> None:
    spec = get_spec("highway")
    assert prompt_version(spec).startswith(PROMPT_VERSION)
    assert prompt_version(spec) != prompt_version(replace(spec, version=spec.version + 1))


def test_scenario_without_background_is_a_clear_error() -> None:
    spec = replace(get_spec("highway"), scenario="racetrack")
    with pytest.raises(ValueError, match="no DTP background text for scenario 'racetrack'"):
        build_prompt(spec, INSTRUCTION)


def test_messages_and_repair_request() -> None:
    spec = get_spec("grf-two-player")
    messages = build_messages(spec, INSTRUCTION)
    assert [m["role"] for m in messages] == ["system", "user"]
    repaired = repair_messages(spec, messages, "I think they should pass a lot.")
    assert [m["role"] for m in repaired] == ["system", "user", "assistant", "user"]
    assert repaired[2]["content"] == "I think they should pass a lot."
    for key in degree_keys(spec):
        assert f'"{key}"' in repaired[3]["content"]
