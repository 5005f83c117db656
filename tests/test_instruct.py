"""The run-time instruction controller, timed scripts and live input."""

from __future__ import annotations

import io
import re
import threading
from pathlib import Path

import numpy as np
import pytest

from envs.styles import get_spec
from lcmsp.dtp.translator import DTPTranslator
from lcmsp.instruct import (
    InstructionController,
    LineReader,
    ScriptEntry,
    env_applier,
    highway_applier,
    load_script,
    parse_live_line,
    parse_script,
)
from lcmsp.llm.loopback import LoopbackLLMServer

HIGHWAY = get_spec("highway")
FIVE = get_spec("grf-5v5")
TABLES = {
    "Drive fast.": '{"speed": 10, "ttc": 3, "change_lane": 6, "lane_preference": 0}',
    "Slow down.": '{"speed": 1, "ttc": 9, "change_lane": 1, "lane_preference": 2}',
    "Attack!": '{"win": 9, "goal": 10, "lose_goal": 2, "hold_ball": 5, "get_possession": 8, "formation": 10, '
               '"spacing": 6, "pass": 5, "shot_type": -1, "move_type": -1}',
    "Park the bus.": '{"win": 3, "goal": 2, "lose_goal": 10, "hold_ball": 3, "get_possession": 4, "formation": 1, '
                     '"spacing": 2, "pass": 4, "shot_type": -1, "move_type": -1}',
}


def _reply(body: dict) -> str:
    instruction = re.search(r"Instruction: (.*)\nAnswer:\s*$", body["messages"][1]["content"])
    return TABLES.get(instruction.group(1) if instruction else "", "no idea")


@pytest.fixture(scope="module")
def highway_env():
    """The real highway env; the controller's styles are read back from it."""
    from envs.highway import HighwayStyleEnv

    env = HighwayStyleEnv()
    env.reset(seed=0)
    yield env
    env.close()


@pytest.fixture(scope="module")
def football_env():
    from envs.football import grf_5v5_v0

    env = grf_5v5_v0.parallel_env()
    env.reset(seed=0)
    yield env
    env.close()


@pytest.fixture
def answering():
    """Set while the LLM server may answer; a test clears it to hold replies back (an event, not a delay)."""
    event = threading.Event()
    event.set()
    yield event
    event.set()


@pytest.fixture
def translator(tmp_path, answering):
    def reply(body: dict) -> str:
        assert answering.wait(30), "the test never released the LLM server"
        return _reply(body)

    with LoopbackLLMServer(reply) as server:
        yield DTPTranslator.from_options("highway", llm=f"openai:m@{server.base_url},retries=0", cache_dir=tmp_path)


@pytest.fixture
def football_translator(tmp_path):
    with LoopbackLLMServer(_reply) as server:
        yield DTPTranslator.from_options("grf-5v5", llm=f"openai:m@{server.base_url},retries=0", cache_dir=tmp_path)


def _speed(style: np.ndarray) -> float:
    return float(style[HIGHWAY.index("speed")])


# -------------------------------------------------------------------- script
def test_script_formats_are_parsed_and_sorted() -> None:
    text = (
        "# warm-up first\n"
        "200\tSlow down.\n"
        "\n"
        "0\tDrive fast.\n"
        "50\tright\tPress high!\n"
        '{"step": 120, "instruction": "Keep the ball.", "target": "left_1"}\n'
        "300 Park the bus now\n"
    )
    assert parse_script(text) == [
        ScriptEntry(0, "Drive fast."),
        ScriptEntry(50, "Press high!", "right"),
        ScriptEntry(120, "Keep the ball.", "left_1"),
        ScriptEntry(200, "Slow down."),
        ScriptEntry(300, "Park the bus now"),
    ]


@pytest.mark.parametrize(
    "text, problem",
    [
        ("ten\tDrive fast.", "line 1: step 'ten' is not a whole number"),
        ("0\tok\n-5\tDrive fast.", "line 2: step '-5' is not a whole number"),
        ("5\t", "line 1: the instruction is empty"),
        ("5\ta\tb\tc", "line 1: expected STEP<TAB>instruction"),
        ('{"step": 3}', 'line 1: a JSON line needs "step" and "instruction"'),
        ('{"step": 3, "instruction": "x"', "line 1: not valid JSON"),
        ('{"step": true, "instruction": "x"}', "step True is not a whole number"),
    ],
)
def test_bad_script_lines_are_named(text: str, problem: str) -> None:
    with pytest.raises(ValueError, match=re.escape(problem)):
        parse_script(text)


def test_script_file(tmp_path: Path) -> None:
    path = tmp_path / "plan.tsv"
    path.write_text("10\tDrive fast.\n", encoding="utf-8")
    assert load_script(path) == [ScriptEntry(10, "Drive fast.")]
    with pytest.raises(ValueError, match="cannot read instruction script"):
        load_script(tmp_path / "missing.tsv")


def test_live_lines() -> None:
    assert parse_live_line("  Drive fast.\n") == (None, "Drive fast.")
    assert parse_live_line("@right press high") == ("right", "press high")
    assert parse_live_line("# a comment") is None and parse_live_line("   ") is None
    with pytest.raises(ValueError, match="@TARGET instruction"):
        parse_live_line("@right")


# ---------------------------------------------------------------- controller
def test_instruction_swaps_the_style_into_the_env(translator, highway_env) -> None:
    env = highway_env
    controller = InstructionController(translator, "highway", highway_applier(env))
    assert controller.style().tolist() == HIGHWAY.neutral().tolist()
    change = controller.instruct("Drive fast.", step=12)
    assert _speed(env.style) == 1.0 and env.style[HIGHWAY.index("lane_left")] == 1.0
    assert np.array_equal(controller.style(), env.style)
    observation, *_ = env.step(1)  # the next step's observation carries the new style
    assert np.array_equal(observation[-HIGHWAY.dim:], env.style)
    assert change.step == 12 and change.translation.degrees["speed"] == 10 and controller.history == [change]


def test_script_applies_each_entry_at_its_step(translator, highway_env) -> None:
    env = highway_env
    script = parse_script("0\tDrive fast.\n5\tSlow down.\n")
    controller = InstructionController(translator, "highway", highway_applier(env), script=script)
    speeds = []
    for step in range(8):
        controller.on_step(step)
        speeds.append(_speed(env.style))
    assert speeds == pytest.approx([1.0] * 5 + [0.1] * 3)
    assert [(c.step, c.source) for c in controller.history] == [(0, "script"), (5, "script")]


def test_live_input_is_translated_in_the_background(translator, answering, highway_env) -> None:
    env = highway_env
    env.set_style(HIGHWAY.neutral())
    controller = InstructionController(translator, "highway", highway_applier(env))
    answering.clear()  # the LLM holds its answers until the step below has run
    reader = LineReader(io.StringIO("Drive fast.\n\n# ignored\nWhat is this?\n"), controller).start()
    assert reader.finished.wait(5)
    assert controller.on_step(1) == []  # still being translated: the episode keeps its style
    answering.set()
    assert controller.wait_idle(10)
    changes = controller.on_step(2)
    controller.close()
    assert [(c.step, c.instruction, c.source) for c in changes] == [(2, "Drive fast.", "live")]
    assert _speed(env.style) == 1.0
    # "What is this?" got no table: reported, style unchanged
    assert [instruction for instruction, _ in controller.errors] == ["What is this?"]
    assert "no readable degree table" in str(controller.errors[0][1])


def test_football_targets(football_translator, football_env) -> None:
    env = football_env
    controller = InstructionController(football_translator, "grf-5v5", env_applier(env), default_target="team_0")
    controller.instruct("Attack!")
    controller.instruct("Park the bus.", target="team_1")
    formation = FIVE.index("formation")
    assert env.style("team_0_player_2")[formation] == 1.0 and env.style("team_1_player_2")[formation] == pytest.approx(0.1)
    assert np.array_equal(controller.style(), env.style("team_0_player_0"))
    env.reset(seed=1)  # a reset draws new styles ...
    controller.start_episode()  # ... and every target gets its own back
    assert env.style("team_0_player_3")[formation] == 1.0 and env.style("team_1_player_0")[formation] == pytest.approx(0.1)


def test_appliers_check_targets(football_env, highway_env) -> None:
    with pytest.raises(ValueError, match="need a target"):
        env_applier(football_env)(None, FIVE.neutral())
    with pytest.raises(ValueError, match="single car"):
        highway_applier(highway_env)("left", HIGHWAY.neutral())


def test_manual_style_is_validated(translator, highway_env) -> None:
    env = highway_env
    controller = InstructionController(translator, "highway", highway_applier(env))
    controller.set_style({"speed": 0.8})
    assert _speed(env.style) == pytest.approx(0.8) and controller.history[-1].source == "manual"
    with pytest.raises(ValueError, match="outside \\[0, 1\\]"):
        controller.set_style({"speed": 3.0})
