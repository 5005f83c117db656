"""End to end: `lcmsp translate` and DTPTranslator against a loopback OpenAI-compatible server."""

from __future__ import annotations

import json
import logging
import re

import pytest

from envs.styles import get_spec
from lcmsp import cli
from lcmsp.dtp.translator import DTPTranslator
from lcmsp.llm.loopback import LoopbackLLMServer
from lcmsp.translator import Translation, make_translator

SECRET = "sk-loopback-secret-7f3a9c1e"
KEY_ENV = "LCMSP_TEST_LLM_KEY"

PARK_THE_BUS = (
    "Sitting deep and compact is the whole point, conceding nothing matters most.\n"
    "```json\n{\"win\": 3, \"goal\": 2, \"lose_goal\": 10, \"hold_ball\": 3, \"get_possession\": 4, "
    "\"formation\": 1, \"spacing\": 2, \"pass\": 4, \"shot_type\": -1, \"move_type\": -1}\n```"
)
# Realistic faults: Style-N keys, a string degree, one style missing, one out of range.
ALL_OUT = (
    "They want goals at any price.\n{'Style-1': 9, 'Style-2': '10/10', 'Style-3': 1, 'Style-5': 12, "
    "'Style-6': 10, 'Style-7': 8, 'Style-8': 4, 'Style-9': 1, 'Style-10': 2}"
)
PROSE_ONLY = "They should defend with everything and never attack."


def _instruction(body: dict) -> str:
    return re.search(r"Instruction: (.*)\nAnswer:\s*$", body["messages"][1]["content"]).group(1)


def _reply(body: dict) -> str:
    """The canned LLM: answers depend on the instruction; a repair request gets a bare table."""
    if len(body["messages"]) > 2:
        return '{"win": 5, "goal": 5, "lose_goal": 9, "hold_ball": 5, "get_possession": 5, "formation": 2, ' \
               '"spacing": 3, "pass": 5, "shot_type": -1, "move_type": -1}'
    instruction = _instruction(body)
    return {"Park the bus.": PARK_THE_BUS, "All-out attack!": ALL_OUT}.get(instruction, PROSE_ONLY)


@pytest.fixture
def server(monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)
    with LoopbackLLMServer(_reply, api_key=SECRET) as running:
        yield running


@pytest.fixture
def llm(server) -> str:
    return f"openai:loop-model@{server.base_url},key_env={KEY_ENV},retries=0"


def run_cli(monkeypatch, capsys, *argv: str) -> tuple[int, str, str]:
    # only the command under test, so that other commands' modules are not needed here
    monkeypatch.setattr(cli, "_COMMANDS", {"translate": cli._COMMANDS["translate"]})
    code = cli.main(["translate", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_translate_prints_table_parameters_and_reasoning(monkeypatch, capsys, server, llm, tmp_path) -> None:
    code, out, _ = run_cli(monkeypatch, capsys, "--scenario", "grf-5v5", "--llm", llm, "--cache-dir", str(tmp_path), "Park the bus.")
    assert code == 0
    assert re.search(r"Style-3\s+lose_goal\s+10/10", out)
    assert re.search(r"Style-9\s+shot_type\s+-1\s+no preference", out)
    assert re.search(r"^\s+formation\s+0\.10$", out, re.M)
    assert re.search(r"^\s+move_sprint\s+0\.00$", out, re.M)
    assert "conceding nothing matters most" in out
    assert "Warnings" not in out
    (request,) = server.requests
    assert request.body["model"] == "loop-model" and request.body["temperature"] == 0.0


def test_json_output_and_warnings_for_faulty_tables(monkeypatch, capsys, server, llm, tmp_path) -> None:
    code, out, _ = run_cli(monkeypatch, capsys, "--scenario", "grf-5v5", "--llm", llm, "--cache-dir", str(tmp_path),
                           "--json", "All-out attack!")
    assert code == 0
    result = json.loads(out)
    assert result["degrees"] == {"win": 9, "goal": 10, "lose_goal": 1, "hold_ball": 5, "get_possession": 10,
                                 "formation": 10, "spacing": 8, "pass": 4, "shot_type": 1, "move_type": 2}
    assert result["style"]["goal"] == 1.0 and result["style"]["hold_ball"] == 0.5  # missing -> neutral
    assert result["style"]["shot_penalty_area"] == 1.0 and result["style"]["move_sprint"] == 1.0
    assert result["style"]["move_run"] == 0.0
    assert any(w.startswith("hold_ball: missing") for w in result["warnings"])
    assert any("degree 12 outside 0-10, clamped to 10" in w for w in result["warnings"])
    assert result["reasoning"] == "They want goals at any price."
    assert result["from_cache"] is False and result["model"] == "loop-model"


def test_repeated_instruction_is_answered_from_the_cache(monkeypatch, capsys, server, llm, tmp_path) -> None:
    args = ("--scenario", "grf-5v5", "--llm", llm, "--cache-dir", str(tmp_path), "--json")
    _, first, _ = run_cli(monkeypatch, capsys, *args, "Park the bus.")
    _, again, _ = run_cli(monkeypatch, capsys, *args, "  Park   the bus. ")
    assert len(server.requests) == 1  # the second call sent nothing
    first, again = json.loads(first), json.loads(again)
    assert again["from_cache"] is True
    assert {k: again[k] for k in ("degrees", "style", "reasoning")} == {k: first[k] for k in ("degrees", "style", "reasoning")}
    # another model, or no cache at all, asks again
    other = llm.replace("loop-model", "other-model")
    run_cli(monkeypatch, capsys, "--scenario", "grf-5v5", "--llm", other, "--cache-dir", str(tmp_path), "Park the bus.")
    run_cli(monkeypatch, capsys, *args, "--no-cache", "Park the bus.")
    assert len(server.requests) == 3


def test_llm_comes_from_the_environment(monkeypatch, capsys, server, llm, tmp_path) -> None:
    monkeypatch.setenv("LCMSP_LLM", llm)
    monkeypatch.setenv("LCMSP_CACHE_DIR", str(tmp_path))
    code, out, _ = run_cli(monkeypatch, capsys, "--scenario", "grf-5v5", "--json", "Park the bus.")
    assert code == 0 and json.loads(out)["degrees"]["lose_goal"] == 10
    assert any(tmp_path.rglob("*.json"))
    monkeypatch.delenv("LCMSP_LLM")
    code, _, err = run_cli(monkeypatch, capsys, "--scenario", "grf-5v5", "Park the bus.")
    assert code == 2 and "pass --llm SPEC or set LCMSP_LLM" in err


def test_answer_without_table_gets_one_repair_request(server, llm, tmp_path) -> None:
    translator = DTPTranslator.from_options("grf-5v5", llm=llm, cache_dir=tmp_path)
    translation = translator.translate("grf-5v5", "Defend!")
    assert len(server.requests) == 2
    repair = server.requests[1].body["messages"]
    assert [m["role"] for m in repair] == ["system", "user", "assistant", "user"]
    assert repair[2]["content"] == PROSE_ONLY
    assert translation.degrees["lose_goal"] == 9
    assert PROSE_ONLY in translation.reasoning
    assert any("repair request" in w for w in translation.warnings)
    # the repaired exchange is cached whole
    assert DTPTranslator.from_options("grf-5v5", llm=llm, cache_dir=tmp_path).translate("grf-5v5", "Defend!").degrees == translation.degrees
    assert len(server.requests) == 2


def test_no_table_after_repair_is_an_error_or_the_chosen_fallback(monkeypatch, capsys, tmp_path) -> None:
    with LoopbackLLMServer(PROSE_ONLY) as silent:
        base = ("--scenario", "highway", "--llm", f"openai:m@{silent.base_url},retries=0", "--cache-dir", str(tmp_path))
        code, out, err = run_cli(monkeypatch, capsys, *base, "Drive fast.")
        assert code == 1 and out == ""
        assert "no readable degree table" in err and "even when asked again" in err
        assert len(silent.requests) == 2  # the question and one repair request
        code, out, _ = run_cli(monkeypatch, capsys, *base, "--on-no-table", "neutral", "--json", "Drive fast.")
    result = json.loads(out)
    assert code == 0
    assert result["style"] == get_spec("highway").to_dict(get_spec("highway").neutral())
    assert any("no readable degree table" in w for w in result["warnings"])
    assert not any(tmp_path.rglob("*.json"))  # failures are not cached


def test_api_key_never_reaches_logs_errors_or_files(monkeypatch, capsys, caplog, server, llm, tmp_path) -> None:
    caplog.set_level(logging.DEBUG)
    transcript = tmp_path / "transcript.jsonl"
    cache_dir = tmp_path / "cache"
    code, out, err = run_cli(monkeypatch, capsys, "--scenario", "grf-5v5", "--llm", llm, "--cache-dir", str(cache_dir),
                             "--record", str(transcript), "Park the bus.")
    assert code == 0
    assert server.requests[0].headers["authorization"] == f"Bearer {SECRET}"  # it was sent ...
    monkeypatch.setenv(KEY_ENV, SECRET + "-wrong")  # ... and a rejected key is not shown either
    code, out2, err2 = run_cli(monkeypatch, capsys, "--scenario", "grf-5v5", "--llm", llm, "--no-cache", "Park the bus.")
    assert code == 1 and "HTTP 401" in err2
    written = "".join(p.read_text() for p in tmp_path.rglob("*") if p.is_file())
    assert written and transcript.is_file()
    for text in (out, err, out2, err2, caplog.text, written):
        assert SECRET not in text


def test_recorded_transcript_replays_exactly(monkeypatch, capsys, server, llm, tmp_path) -> None:
    transcript = tmp_path / "run.jsonl"
    args = ("--scenario", "grf-5v5", "--no-cache", "--json")
    _, recorded, _ = run_cli(monkeypatch, capsys, *args, "--llm", llm, "--record", str(transcript), "All-out attack!")
    _, replayed, _ = run_cli(monkeypatch, capsys, *args, "--llm", f"replay:{transcript}", "All-out attack!")
    assert len(server.requests) == 1
    assert json.loads(replayed) == json.loads(recorded)
    code, _, err = run_cli(monkeypatch, capsys, *args, "--llm", f"replay:{transcript}", "Something new.")
    assert code == 1 and "no reply recorded" in err


def test_make_translator_builds_dtp(server, llm, tmp_path) -> None:
    translator = make_translator("dtp", scenario="highway", llm=llm, cache_dir=tmp_path)
    assert isinstance(translator, DTPTranslator) and translator.name == "dtp"


def test_unknown_scenario_fails_before_any_request(monkeypatch, capsys, server, llm) -> None:
    code, _, err = run_cli(monkeypatch, capsys, "--scenario", "grf-11v11", "--llm", llm, "Park the bus.")
    assert code == 2 and "unknown scenario 'grf-11v11'" in err
    assert server.requests == []


def test_other_translators_go_through_make_translator(monkeypatch, capsys) -> None:
    """The shipped TALAR model through the CLI, options passed on; the same translation as from the Python API."""
    from baselines.talar.translator import default_model_path

    model = str(default_model_path("highway"))
    instruction = "Drive fast and stay in the left lane."
    code, out, _ = run_cli(monkeypatch, capsys, "--scenario", "highway", "--translator", "talar",
                           "--option", f"model_path={model}", "--json", instruction)
    assert code == 0
    printed = json.loads(out)
    expected = make_translator("talar", scenario="highway", model_path=model).translate("highway", instruction)
    assert printed["translator"] == "talar" and printed["scenario"] == "highway"
    assert printed["style"] == pytest.approx(dict(zip(get_spec("highway").names, expected.style.tolist())), abs=1e-6)
    code, _, err = run_cli(monkeypatch, capsys, "--scenario", "highway", "--translator", "talar",
                           "--option", "checkpoint=runs/talar.pt", instruction)
    assert code != 0 and "unknown TALAR option(s) checkpoint" in err
