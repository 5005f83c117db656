"""The degree-table parser on answers written the way LLMs really write them."""

from __future__ import annotations

import pytest

from envs.styles import get_spec
from lcmsp.dtp.parsing import NoDegreeTableError, parse_answer
from lcmsp.translator import degrees_to_style

FIVE = get_spec("grf-5v5")
HIGHWAY = get_spec("highway")
TWO = get_spec("grf-two-player")

# The degree table of "park the bus" used across the corpus, in every spelling.
PARK = {"win": 3, "goal": 2, "lose_goal": 10, "hold_ball": 3, "get_possession": 4,
        "formation": 1, "spacing": 2, "pass": 4, "shot_type": -1, "move_type": -1}

REASONING = (
    "The instruction asks for a deep, compact block.\n"
    "Style-7 (Spacing): compactness matters, so a low value around 2.\n"
    "Style-3 (Lose Goal): conceding nothing is the point, so 10."
)

CORPUS = {
    "json code fence": REASONING + '\n\n```json\n{"win": 3, "goal": 2, "lose_goal": 10, "hold_ball": 3, '
    '"get_possession": 4, "formation": 1, "spacing": 2, "pass": 4, "shot_type": -1, "move_type": -1}\n```',
    "fence without language, pretty printed": REASONING + "\n```\n{\n  \"win\": 3,\n  \"goal\": 2,\n  \"lose_goal\": 10,\n"
    "  \"hold_ball\": 3,\n  \"get_possession\": 4,\n  \"formation\": 1,\n  \"spacing\": 2,\n  \"pass\": 4,\n"
    "  \"shot_type\": -1,\n  \"move_type\": -1\n}\n```\nLet me know if you want changes.",
    "inline json after prose": REASONING + ' So the table is {"win": 3, "goal": 2, "lose_goal": 10, "hold_ball": 3, '
    '"get_possession": 4, "formation": 1, "spacing": 2, "pass": 4, "shot_type": -1, "move_type": -1}.',
    "python dict, Style-N keys": REASONING + "\nResult: {'Style-1': 3, 'Style-2': 2, 'Style-3': 10, 'Style-4': 3, "
    "'Style-5': 4, 'Style-6': 1, 'Style-7': 2, 'Style-8': 4, 'Style-9': -1, 'Style-10': -1}",
    "bare quoted pairs, no braces (the paper's appendix B answer)": REASONING + "\nBased on the reasoning above, the "
    "corresponding style levels are: 'Style-1': 3, 'Style-2': 2, 'Style-3': 10, 'Style-4': 3, 'Style-5': 4,\n"
    "'Style-6': 1, 'Style-7': 2, 'Style-8': 4, 'Style-9': -1, 'Style-10': -1",
    "style_N keys, string degrees": REASONING + '\n```json\n{"style_1": "3", "style_2": "2/10", "style_3": "10/10", '
    '"style_4": "3", "style_5": "4 (moderate)", "style_6": "1", "style_7": "20%", "style_8": "4", '
    '"style_9": "-1", "style_10": "none"}\n```',
    "meta-behaviour names as keys": REASONING + '\n```json\n{"Win": 3, "Goal": 2, "Lose Goal": 10, "Hold Ball": 3, '
    '"Get Possession": 4, "Formation": 1, "Spacing": 2, "Pass": 4, "Shot Type": null, "Move Type": "no preference"}\n```',
    "labelled keys 'Style-3 (Lose Goal)'": REASONING + '\n```json\n{"Style-1 (Win)": 3, "Style-2 (Goal)": 2, '
    '"Style-3 (Lose Goal)": 10, "Style-4 (Hold Ball)": 3, "Style-5 (Get Possession)": 4, "Style-6 (Formation)": 1, '
    '"Style-7 (Spacing)": 2, "Style-8 (Pass)": 4, "Style-9 (Shot Type)": -1, "Style-10 (Move Type)": -1}\n```',
    "trailing commas and comments": REASONING + "\n```json\n{\n  \"win\": 3, // defence first\n  \"goal\": 2,\n"
    "  \"lose_goal\": 10,\n  \"hold_ball\": 3,\n  \"get_possession\": 4,\n  \"formation\": 1, /* deep */\n"
    "  \"spacing\": 2,\n  \"pass\": 4,\n  \"shot_type\": -1,\n  \"move_type\": -1,\n}\n```",
    "unquoted keys": REASONING + "\n{win: 3, goal: 2, lose_goal: 10, hold_ball: 3, get_possession: 4, formation: 1, "
    "spacing: 2, pass: 4, shot_type: -1, move_type: -1}",
    "nested under a key, reasoning inside": '{"reasoning": "Deep compact block, conceding nothing.", "degrees": '
    '{"win": 3, "goal": 2, "lose_goal": 10, "hold_ball": 3, "get_possession": 4, "formation": 1, "spacing": 2, '
    '"pass": 4, "shot_type": -1, "move_type": -1}}',
    "list of objects": REASONING + '\n```json\n[{"style": "Style-1", "degree": 3}, {"style": "Style-2", "degree": 2}, '
    '{"style": "Style-3", "degree": 10}, {"style": "Style-4", "degree": 3}, {"style": "Style-5", "degree": 4}, '
    '{"style": "Style-6", "degree": 1}, {"style": "Style-7", "degree": 2}, {"style": "Style-8", "degree": 4}, '
    '{"style": "Style-9", "degree": -1}, {"style": "Style-10", "degree": -1}]\n```',
    "values as objects": REASONING + '\n```json\n{"win": {"degree": 3, "why": "defence first"}, "goal": {"value": 2}, '
    '"lose_goal": {"degree": 10}, "hold_ball": {"degree": 3}, "get_possession": {"degree": 4}, '
    '"formation": {"degree": 1}, "spacing": {"degree": 2}, "pass": {"degree": 4}, "shot_type": {"option": -1}, '
    '"move_type": {"option": -1}}\n```',
    "markdown table": REASONING + "\n\n| Style | Name | Degree |\n|---|---|---|\n| Style-1 | win | 3 |\n"
    "| Style-2 | goal | 2 |\n| Style-3 | lose_goal | 10 |\n| Style-4 | hold_ball | 3 |\n| Style-5 | get_possession | 4 |\n"
    "| Style-6 | formation | 1 |\n| Style-7 | spacing | 2 |\n| Style-8 | pass | 4 |\n| Style-9 | shot_type | -1 |\n"
    "| Style-10 | move_type | -1 |\n",
    "bulleted lines with bold keys": REASONING + "\n\nFinal degrees:\n- **Style-1 (Win)**: 3\n- **Style-2 (Goal)**: 2\n"
    "- **Style-3 (Lose Goal)**: 10\n- **Style-4 (Hold Ball)**: 3\n- **Style-5 (Get Possession)**: 4\n"
    "- **Style-6 (Formation)**: 1\n- **Style-7 (Spacing)**: 2\n- **Style-8 (Pass)**: 4\n"
    "- **Style-9 (Shot Type)**: -1\n- **Style-10 (Move Type)**: -1",
    "draft then corrected table (the last wins)": REASONING + '\nFirst guess: {"win": 5, "goal": 5, "lose_goal": 5, '
    '"hold_ball": 5, "get_possession": 5, "formation": 5, "spacing": 5, "pass": 5, "shot_type": 0, "move_type": 0}\n'
    'On reflection the team should sit deeper:\n```json\n{"win": 3, "goal": 2, "lose_goal": 10, "hold_ball": 3, '
    '"get_possession": 4, "formation": 1, "spacing": 2, "pass": 4, "shot_type": -1, "move_type": -1}\n```',
    "think tags of a reasoning model": '<think>Maybe {"win": 9, "goal": 9, "lose_goal": 0, "hold_ball": 9, '
    '"get_possession": 9, "formation": 9, "spacing": 9, "pass": 9, "shot_type": 1, "move_type": 2}? No, they want '
    'defence.</think>\n' + REASONING + '\n```json\n{"win": 3, "goal": 2, "lose_goal": 10, "hold_ball": 3, '
    '"get_possession": 4, "formation": 1, "spacing": 2, "pass": 4, "shot_type": -1, "move_type": -1}\n```',
}


@pytest.mark.parametrize("name", list(CORPUS))
def test_corpus_answer_gives_the_table(name: str) -> None:
    parsed = parse_answer(FIVE, CORPUS[name])
    assert parsed.degrees == PARK, name
    assert parsed.warnings == [], name
    # The chosen table is cut out of the reasoning, the prose around it is kept.
    assert "lose_goal\": 10" not in parsed.reasoning
    if REASONING in CORPUS[name]:
        assert "deep, compact block" in parsed.reasoning


def test_reasoning_inside_json_is_kept() -> None:
    parsed = parse_answer(FIVE, CORPUS["nested under a key, reasoning inside"])
    assert "conceding nothing" in parsed.reasoning


def test_option_group_answered_by_option_name_label_or_description() -> None:
    answer = '```json\n{"shot_type": "close range", "move_type": "move_sprint"}\n```'
    assert parse_answer(FIVE, answer).degrees == {"shot_type": 0, "move_type": 2}
    assert parse_answer(HIGHWAY, '{"lane_preference": "right lane"}').degrees == {"lane_preference": 2}


def test_ambiguous_option_text_is_reported_not_guessed() -> None:
    # "goal area" is in the description of both shot options
    parsed = parse_answer(FIVE, '{"win": 7, "shot_type": "goal area"}')
    assert parsed.degrees == {"win": 7}
    assert any("shot_type" in warning and "goal area" in warning for warning in parsed.warnings)


def test_bool_option_names_as_keys_select_that_option() -> None:
    parsed = parse_answer(FIVE, '{"shot_goal_area": 0, "shot_penalty_area": 1, "move_dribble": true}')
    assert parsed.degrees == {"shot_type": 1, "move_type": 1}


def test_single_option_group_accepts_true_false() -> None:
    parsed = parse_answer(TWO, '{"hold_ball": true, "pass": false}')
    assert parsed.degrees == {"hold_ball": 0, "pass": -1}


def test_fractional_degree_is_rounded_and_reported() -> None:
    parsed = parse_answer(HIGHWAY, '{"speed": 6.5, "ttc": "7.2", "change_lane": 3}')
    assert parsed.degrees == {"speed": 7, "ttc": 7, "change_lane": 3}
    assert sum("rounded" in warning for warning in parsed.warnings) == 2


def test_missing_styles_become_neutral_with_a_warning() -> None:
    parsed = parse_answer(HIGHWAY, 'Fast please. {"speed": 10}')
    style, warnings = degrees_to_style(HIGHWAY, parsed.degrees)
    assert style[HIGHWAY.index("speed")] == 1.0
    assert style[HIGHWAY.index("ttc")] == 0.5 and style[HIGHWAY.index("change_lane")] == 0.5
    assert not style[[HIGHWAY.index(n) for n in ("lane_left", "lane_middle", "lane_right")]].any()
    assert {w.split(":")[0] for w in warnings} == {"ttc", "change_lane", "lane_preference"}


def test_out_of_range_degrees_are_clamped_with_a_warning() -> None:
    parsed = parse_answer(HIGHWAY, '{"speed": 12, "ttc": -3, "change_lane": 5, "lane_preference": 7}')
    assert parsed.degrees == {"speed": 12, "ttc": -3, "change_lane": 5, "lane_preference": 7}
    style, warnings = degrees_to_style(HIGHWAY, parsed.degrees)
    assert style[HIGHWAY.index("speed")] == 1.0 and style[HIGHWAY.index("ttc")] == 0.0
    assert any("clamped to 10" in w for w in warnings) and any("clamped to 0" in w for w in warnings)
    assert any(w.startswith("lane_preference: option 7") for w in warnings)


def test_unknown_keys_and_unreadable_values_are_reported() -> None:
    parsed = parse_answer(HIGHWAY, '{"speed": "high", "ttc": 8, "Style-12": 3, "mood": "happy"}')
    assert parsed.degrees == {"ttc": 8}
    text = " | ".join(parsed.warnings)
    assert "'high'" in text and "'Style-12'" in text and "'mood'" in text


def test_null_float_degree_is_neutral_and_reported() -> None:
    parsed = parse_answer(HIGHWAY, '{"speed": null, "ttc": 8, "change_lane": 2, "lane_preference": -1}')
    assert parsed.degrees["speed"] == 5
    assert any(w.startswith("speed: no degree given") for w in parsed.warnings)


def test_same_style_given_twice_keeps_the_later_and_says_so() -> None:
    parsed = parse_answer(FIVE, '{"Style-3": 8, "lose_goal": 10}')
    assert parsed.degrees == {"lose_goal": 10}
    assert any("given twice" in w for w in parsed.warnings)


def test_truncated_json_still_yields_the_pairs_it_has() -> None:
    # an answer cut off by max_tokens
    parsed = parse_answer(FIVE, 'Reasoning...\n```json\n{"win": 3, "goal": 2, "lose_goal": 10, "hold_ba')
    assert parsed.degrees == {"win": 3, "goal": 2, "lose_goal": 10}


def test_prose_mentions_do_not_beat_the_table() -> None:
    answer = "Style-6: 9 would be too high.\n\n" + CORPUS["json code fence"]
    assert parse_answer(FIVE, answer).degrees == PARK


def test_apostrophes_in_prose_do_not_hide_a_table() -> None:
    answer = "Don't attack; it's about defence. {'win': 3, 'lose_goal': 10}"
    assert parse_answer(FIVE, answer).degrees == {"win": 3, "lose_goal": 10}


@pytest.mark.parametrize(
    "answer",
    [
        "",
        "I am sorry, I cannot help with that.",
        "The team should defend deeply and keep compact, with little interest in scoring.",
        '```json\n{"foo": 1, "bar": 2}\n```',
        "{this is not json at all}",
        "Style-7 (Spacing): a low value. Style-3 (Lose Goal): a very high value.",
    ],
)
def test_no_table_raises_a_clear_error(answer: str) -> None:
    with pytest.raises(NoDegreeTableError, match="no degree table"):
        parse_answer(FIVE, answer)


def test_flat_json_with_a_reasoning_field() -> None:
    parsed = parse_answer(HIGHWAY, '{"reasoning": "Hurry, but safely.", "speed": 9, "ttc": 6, "change_lane": 3, '
                                   '"lane_preference": -1}')
    assert parsed.degrees == {"speed": 9, "ttc": 6, "change_lane": 3, "lane_preference": -1}
    assert parsed.warnings == [] and parsed.reasoning == "Hurry, but safely."
