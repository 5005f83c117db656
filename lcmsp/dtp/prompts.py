"""The Degree-to-Parameter prompt (paper section 4.3, Figure 3, appendix B).

A prompt is built for one scenario from four parts that stay fixed for it and
one that changes:

1. a background paragraph about the scenario (``Scenario.description``);
2. an introduction of every style, generated from the scenario's
   :class:`~envs.styles.StyleSpec` (never a hand-written list);
3. a table of the two style types and how each is answered;
4. few-shot examples (:data:`EXAMPLES`), whose tables are rendered from the
   spec too, so they always name every style;
5. the user's instruction, with the answer format asked for.

The LLM answers with its reasoning and a JSON degree table keyed by style
name (:func:`lcmsp.translator.degree_keys`): Float styles take a degree 0-10,
option groups an option index or -1 for no preference.

Bump :data:`PROMPT_VERSION` whenever the text changes: it is part of the
cache key, so old cached answers are not reused for a different prompt.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Mapping

from envs.scenarios import get_scenario, scenario_names
from envs.styles import OptionGroup, StyleParam, StyleSpec
from lcmsp.translator import FLOAT_DEGREES, NO_PREFERENCE, degree_keys, neutral_degrees

PROMPT_VERSION = "dtp-1"

SYSTEM_PROMPT = (
    "You turn plain-language instructions into numeric style settings for a trained control policy. "
    "You think about what the instruction asks for, then answer with a degree table in JSON."
)

_STYLE_INTRO = (
    "Each style weights one meta-behaviour, that is one part of the reward the policy was trained with; "
    "all styles act together and some pull against others. Two kinds of style exist:"
)

_TYPE_TABLE = f"""| Style type | What you write | How to read it |
|---|---|---|
| Float | a whole number from 0 to {FLOAT_DEGREES} | 0: avoid or ignore this behaviour entirely; {FLOAT_DEGREES // 2}: no particular preference; {FLOAT_DEGREES}: seek it as much as possible |
| Option | an option index (0, 1, ...) or {NO_PREFERENCE} | the index of the one option the instruction calls for; {NO_PREFERENCE} when it calls for none of them |"""

@dataclass(frozen=True)
class Example:
    """A worked few-shot example.

    ``degrees`` names only the styles the instruction is about; every other
    style is shown at its neutral degree. Option groups are given by option
    *name* (``"area_y_left"``), so an example stays right if options are
    reordered, and fails loudly if one is renamed.
    """

    instruction: str
    reasoning: str
    degrees: Mapping[str, int | str]


EXAMPLES: dict[str, tuple[Example, ...]] = {
    "highway": (
        Example(
            "I'm late for a meeting, get me there quickly, but please no wild weaving between cars.",
            "Being late means the top speed matters most (speed 10). \"No wild weaving\" limits lane changes "
            "(change_lane 2) and suggests keeping some room ahead (ttc 6). No lane is asked for.",
            {"speed": 10, "ttc": 6, "change_lane": 2},
        ),
        Example(
            "There's fragile glass in the boot. Drive gently and keep to the right-hand lane.",
            "Fragile cargo calls for a low speed (speed 2), a long gap to the car ahead (ttc 10) and almost no "
            "lane changes (change_lane 1). The right-hand lane is named explicitly.",
            {"speed": 2, "ttc": 10, "change_lane": 1, "lane_preference": "lane_right"},
        ),
    ),
    "grf-single-player": (
        Example(
            "Work down the left touchline and try your luck from distance.",
            "The left touchline is the left wing (area_y: left). Trying from distance means shooting from the "
            "penalty area rather than close in. Nothing is said about which third or how to carry the ball.",
            {"area_y": "area_y_left", "shot_type": "shot_penalty_area"},
        ),
        Example(
            "Stay high up the pitch in the middle and take defenders on with close control.",
            "High up the pitch is the attacking third; the middle is the central channel. Taking defenders on "
            "with close control is dribbling. No shooting distance is asked for.",
            {"area_x": "area_x_front", "area_y": "area_y_centre", "move_type": "move_dribble"},
        ),
    ),
    "grf-two-player": (
        Example(
            "Knock it about between the two of you and don't rush forward.",
            "Knocking it about between the players is passing. Not rushing forward fits a team that stays "
            "around midfield (balanced). Holding, shooting and carrying the ball are not mentioned.",
            {"pass": "pass", "formation_type": "formation_balanced"},
        ),
        Example(
            "Push right up on their goal and only shoot when you're close in.",
            "Pushing up on their goal is the high press formation. Shooting only when close in means shots "
            "from inside the goal area.",
            {"formation_type": "formation_press", "shot_type": "shot_goal_area"},
        ),
    ),
    "grf-5v5": (
        Example(
            "Everybody forward! We need goals, shoot whenever you get a sight of goal.",
            "Scoring is the priority (goal 10) and the result matters (win 8), while conceding is accepted as "
            "a risk (lose_goal 2). Everyone forward means a high line (formation 9) and width (spacing 7), and "
            "winning the ball back quickly helps (get_possession 7). Shooting at every sight of goal includes "
            "longer shots, from the penalty area. Sprinting suits the urgency. Keeping the ball and passing "
            "are secondary (hold_ball 3, pass 4).",
            {"win": 8, "goal": 10, "lose_goal": 2, "hold_ball": 3, "get_possession": 7, "formation": 9,
             "spacing": 7, "pass": 4, "shot_type": "shot_penalty_area", "move_type": "move_sprint"},
        ),
        Example(
            "Patient possession football: short passes, stay close to each other, never give the ball away.",
            "Short passing is central (pass 10) and keeping the ball comes first (hold_ball 9). Staying close "
            "means compact spacing (spacing 2), and never giving it away means winning it back fast when lost "
            "(get_possession 8). Close control fits short passing (dribble). Scoring, the result and the "
            "team's height are not mentioned.",
            {"hold_ball": 9, "get_possession": 8, "spacing": 2, "pass": 10, "move_type": "move_dribble"},
        ),
    ),
}


def prompt_version(spec: StyleSpec) -> str:
    """The version of the prompt for ``spec``: the template's and the spec's, together."""
    return f"{PROMPT_VERSION}/{spec.scenario}-v{spec.version}"


def style_labels(spec: StyleSpec) -> dict[str, str]:
    """Degree-table key -> its ``Style-N`` label, numbered in prompt order from 1."""
    return {key: f"Style-{number}" for number, key in enumerate(degree_keys(spec), start=1)}


def example_table(spec: StyleSpec, example: Example) -> dict[str, int]:
    """The full degree table of a few-shot example (neutral for styles it does not mention)."""
    table = neutral_degrees(spec)
    groups = {g.name: g for g in spec.groups}
    for key, value in example.degrees.items():
        if key not in table:
            raise ValueError(f"example {example.instruction!r} for {spec.scenario} names unknown style {key!r}")
        if key in groups:
            if not isinstance(value, str) or value not in groups[key].options:
                raise ValueError(
                    f"example {example.instruction!r}: {key} must name one of {', '.join(groups[key].options)}"
                )
            table[key] = groups[key].options.index(value)
        else:
            table[key] = int(value)
    return table


def _float_line(label: str, param: StyleParam) -> str:
    return (
        f'- {label}, key "{param.name}" ({param.meta_behaviour}, Float): {param.description}. '
        f"0 means {param.low}; {FLOAT_DEGREES} means {param.high}."
    )


def _group_line(label: str, spec: StyleSpec, group: OptionGroup) -> str:
    options = "; ".join(
        f"{index} = {spec.param(name).description} ({name})" for index, name in enumerate(group.options)
    )
    return (
        f'- {label}, key "{group.name}" ({group.meta_behaviour}, Option): {group.description}. '
        f"{NO_PREFERENCE} = no preference; {options}."
    )


def _style_introduction(spec: StyleSpec) -> str:
    labels = style_labels(spec)
    lines = [f"The styles of this scenario, {len(labels)} in all:"]
    lines += [_float_line(labels[p.name], p) for p in spec.float_params]
    lines += [_group_line(labels[g.name], spec, g) for g in spec.groups]
    return "\n".join(lines)


def _answer_format(spec: StyleSpec) -> str:
    keys = ", ".join(f'"{key}"' for key in degree_keys(spec))
    return (
        "Answer in two parts. First reason briefly: which styles does the instruction concern, in which "
        "direction and how strongly? Styles it does not touch stay at no preference. Then give the degree "
        "table as one JSON object inside a ```json code block, with exactly these keys: "
        f"{keys}. Float values are whole numbers 0-{FLOAT_DEGREES}; option values are an option index or "
        f"{NO_PREFERENCE}."
    )


def _examples(spec: StyleSpec) -> str:
    parts = []
    for number, example in enumerate(EXAMPLES.get(spec.scenario, ()), start=1):
        table = json.dumps(example_table(spec, example))
        parts.append(
            f"Example {number}\nInstruction: {example.instruction}\nAnswer:\n{example.reasoning}\n```json\n{table}\n```"
        )
    return "\n\n".join(parts)


def build_prompt(spec: StyleSpec, instruction: str) -> str:
    """The full user prompt asking for the degree table of ``instruction``."""
    background = get_scenario(spec.scenario).description if spec.scenario in scenario_names() else ""
    if not background:
        raise ValueError(f"no DTP background text for scenario {spec.scenario!r}; register it "
                         "(envs.scenarios.register_scenario) with a description")
    sections = [
        f"Scenario\n{background} The way it behaves is set by style parameters.",
        f"{_STYLE_INTRO}\n\n{_TYPE_TABLE}",
        _style_introduction(spec),
        _answer_format(spec),
    ]
    examples = _examples(spec)
    if examples:
        sections.append(f"Worked examples\n\n{examples}")
    sections.append(f"Now the real instruction.\nInstruction: {instruction.strip()}\nAnswer:")
    return "\n\n".join(sections)


def build_messages(spec: StyleSpec, instruction: str) -> list[dict[str, str]]:
    """The chat messages sent to the LLM for ``instruction``."""
    return [
        {"role": "system", "content": SYSTEM_PROMPT},
        {"role": "user", "content": build_prompt(spec, instruction)},
    ]


def repair_messages(spec: StyleSpec, messages: list[dict[str, str]], reply: str) -> list[dict[str, str]]:
    """The follow-up asking once more for the table when ``reply`` had none that could be read."""
    keys = ", ".join(f'"{key}"' for key in degree_keys(spec))
    request = (
        "I could not find the degree table in your answer. Reply with only the JSON object, nothing else: "
        f"keys {keys}; Float values 0-{FLOAT_DEGREES}, option values an option index or {NO_PREFERENCE}."
    )
    return [*messages, {"role": "assistant", "content": reply}, {"role": "user", "content": request}]
