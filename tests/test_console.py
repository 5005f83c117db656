"""The live coach console (`lcmsp serve`): message validation, the app over FastAPI's TestClient, and a real browser.

The browser tests run Debian's headless chromium through Selenium against a
uvicorn server started here on a free loopback port, playing the real envs.
They save a screenshot to a temporary folder and, when ``LCMSP_ARTIFACTS`` is
set, to that folder too.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from envs.styles import get_spec
from lcmsp.console.app import LOOPBACK_NAMES, create_app, is_loopback, serve
from lcmsp.console.live import MAX_PENDING_INSTRUCTIONS, LiveConfig, LiveMatch
from lcmsp.console.messages import (MAX_INSTRUCTION_CHARS, Instruct, MessageError, Pause, Restart, SetSpeed,
                                    SetStyle, merge_style, parse_message)
from lcmsp.dtp.translator import DTPTranslator
from lcmsp.llm.loopback import LoopbackLLMServer
from marl.policy import load_policy

SINGLE = get_spec("grf-single-player")
HIGHWAY = get_spec("highway")
TEAM0 = ("team_0",)
CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


# ------------------------------------------------------------------ messages
def _parse(message, spec=SINGLE, teams=TEAM0):
    return parse_message(message if isinstance(message, str) else json.dumps(message), spec, teams)


def test_valid_messages_become_commands() -> None:
    assert _parse({"type": "instruct", "team": "team_0", "text": "  shoot\n from   far "}) == Instruct("team_0", "shoot from far")
    # One controlled team: the team may be left out.
    assert _parse({"type": "instruct", "text": "run"}) == Instruct("team_0", "run")
    assert _parse({"type": "style", "values": {"move_run": 1, "area_x_back": 0}}) == \
        SetStyle("team_0", {"move_run": 1.0, "area_x_back": 0.0})
    assert _parse({"type": "style", "values": {"speed": 0.75}}, HIGHWAY, ("ego",)) == SetStyle("ego", {"speed": 0.75})
    assert _parse({"type": "speed", "value": 2}) == SetSpeed(2.0)
    assert _parse({"type": "speed", "value": "max"}) == SetSpeed(None)
    assert _parse({"type": "pause", "paused": True}) == Pause(True)
    assert _parse({"type": "restart"}) == Restart()


@pytest.mark.parametrize("message, words", [
    ({"type": "instruct", "text": "   "}, "empty"),
    ({"type": "instruct", "text": "x" * (MAX_INSTRUCTION_CHARS + 1)}, f"{MAX_INSTRUCTION_CHARS + 1} characters long"),
    ({"type": "instruct", "text": 5}, "must be text"),
    ({"type": "instruct", "team": "team_1", "text": "run"}, "unknown team 'team_1'"),
    ({"type": "style", "values": {"move_run": 0.5}}, "must be 0 or 1"),
    ({"type": "style", "values": {"move_run": True}}, "must be a number"),
    ({"type": "style", "values": {"move_run": "1"}}, "must be a number"),
    ({"type": "style", "values": {"warp": 1}}, "unknown style parameter 'warp'"),
    ({"type": "style", "values": {}}, "\"values\" must be an object"),
    ({"type": "style", "values": {"area_x_front": 1, "area_x_back": 1}}, "one option at a time"),
    ({"type": "speed", "value": 3}, "speed must be one of"),
    ({"type": "speed", "value": True}, "speed must be one of"),
    ({"type": "pause", "paused": "yes"}, "true or false"),
    ({"type": "teleport"}, "unknown message type 'teleport'"),
    ({"text": "run"}, "unknown message type None"),
    ([1, 2], "JSON object"),
    ("{not json", "not valid JSON"),
    ("x" * 9000, "9000 characters long"),
])
def test_bad_messages_are_refused_with_a_sentence(message, words) -> None:
    with pytest.raises(MessageError) as caught:
        _parse(message)
    assert words in str(caught.value)


def test_float_sliders_are_checked_against_their_range() -> None:
    for value in (1.01, -0.2):
        with pytest.raises(MessageError, match=r"outside \[0, 1\]"):
            _parse({"type": "style", "values": {"speed": value}}, HIGHWAY, ("ego",))
    # Python's json reads NaN and Infinity, which no slider sends.
    with pytest.raises(MessageError, match="must be a number"):
        _parse('{"type": "style", "values": {"speed": NaN}}', HIGHWAY, ("ego",))


def test_errors_name_the_team_whose_box_shows_them() -> None:
    with pytest.raises(MessageError) as caught:
        _parse({"type": "instruct", "team": "team_0", "text": ""})
    assert caught.value.team == "team_0"
    with pytest.raises(MessageError) as caught:
        _parse("[]")
    assert caught.value.team is None


def test_binary_messages_are_refused() -> None:
    with pytest.raises(MessageError, match="JSON text"):
        parse_message(b'{"type": "restart"}', SINGLE, TEAM0)


def test_switching_an_option_on_switches_its_exclusive_group_off() -> None:
    style = SINGLE.neutral()
    style[SINGLE.index("area_x_front")] = 1.0
    style[SINGLE.index("move_run")] = 1.0
    merged = SINGLE.to_dict(merge_style(SINGLE, style, {"area_x_back": 1.0}))
    assert (merged["area_x_front"], merged["area_x_middle"], merged["area_x_back"]) == (0.0, 0.0, 1.0)
    assert merged["move_run"] == 1.0  # another group keeps its option
    # Switching an option off leaves the rest of its group alone.
    merged = SINGLE.to_dict(merge_style(SINGLE, style, {"area_x_middle": 0.0}))
    assert merged["area_x_front"] == 1.0
    highway = HIGHWAY.to_dict(merge_style(HIGHWAY, HIGHWAY.neutral(), {"speed": 0.9, "lane_left": 1.0}))
    assert highway == pytest.approx({"speed": 0.9, "ttc": 0.5, "change_lane": 0.5, "lane_left": 1.0,
                                     "lane_middle": 0.0, "lane_right": 0.0})


# ------------------------------------------------------------------ the app over TestClient
# The DTP translator's LLM is a loopback server speaking the OpenAI protocol (the one fake: no LLM here).
_TABLES = {"Go forward and run down the right.": '{"area_x": 0, "area_y": 2, "shot_type": -1, "move_type": 0}'}


def _reply(body: dict) -> str:
    instruction = re.search(r"Instruction: (.*)\nAnswer:\s*$", body["messages"][1]["content"])
    return _TABLES.get(instruction.group(1) if instruction else "", "no idea")


@pytest.fixture
def llm():
    with LoopbackLLMServer(_reply) as server:
        yield server


@pytest.fixture
def app_match(llm, tmp_path):
    translator = DTPTranslator.from_options("grf-single-player", llm=f"openai:m@{llm.base_url},retries=0",
                                            cache_dir=tmp_path)
    match = LiveMatch("grf-single-player", load_policy("random", "grf-single-player", seed=0), translator,
                      LiveConfig(speed=4.0))
    with TestClient(create_app(match)) as client:
        yield client, match


def _until(ws, predicate, timeout_s: float = 20.0) -> dict:
    """Read messages until one satisfies ``predicate``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        message = ws.receive_json()
        if predicate(message):
            return message
    raise AssertionError("no such message within the time limit")


def _env_style(match: LiveMatch, agent: str = "team_0_player_0") -> dict[str, float]:
    return SINGLE.to_dict(match.env.style(agent))


def _steps_rise(match: LiveMatch, wait_s: float = 1.0) -> bool:
    start = match.steps_played
    time.sleep(wait_s)
    return match.steps_played > start


def test_a_style_message_changes_the_running_envs_style(app_match) -> None:
    client, match = app_match
    with client.websocket_connect("/ws") as ws:
        meta = ws.receive_json()
        assert meta["type"] == "meta" and meta["teams"] == ["team_0"]
        assert [g["name"] for g in meta["groups"]] == ["area_x", "area_y", "shot_type", "move_type"]
        ws.send_text(json.dumps({"type": "style", "team": "team_0", "values": {"area_x_front": 1, "move_dribble": 1}}))
        event = _until(ws, lambda m: m["type"] == "style")
        assert event["source"] == "manual" and event["style"]["area_x_front"] == 1.0
        style = _env_style(match)
        assert (style["area_x_front"], style["move_dribble"], style["move_run"]) == (1.0, 1.0, 0.0)
        # The next frame shows it too.
        frame = _until(ws, lambda m: m["type"] == "frame" and m["step"] > event["step"])
        assert frame["teams"]["team_0"]["style"]["area_x_front"] == 1.0
        ws.send_text(json.dumps({"type": "style", "values": {"area_x_back": 1}}))
        _until(ws, lambda m: m["type"] == "style" and m["style"]["area_x_back"] == 1.0)
        style = _env_style(match)
        assert (style["area_x_front"], style["area_x_back"], style["move_dribble"]) == (0.0, 1.0, 1.0)


def test_bad_input_is_answered_and_changes_nothing(app_match) -> None:
    client, match = app_match
    with client.websocket_connect("/ws") as ws:
        ws.receive_json()
        before = _env_style(match)
        for text, words in [('{"type": "style", "values": {"move_run": 7}}', "must be 0 or 1"),
                            ('{"type": "style", "values": {"move_run": -1}}', "must be 0 or 1"),
                            ("not json at all", "not valid JSON"),
                            ('{"type": "instruct", "text": ""}', "empty")]:
            ws.send_text(text)
            error = _until(ws, lambda m: m["type"] == "error")
            assert words in error["message"]
        ws.send_bytes(b"\x00\x01")
        assert "JSON text" in _until(ws, lambda m: m["type"] == "error")["message"]
        assert _env_style(match) == before
        assert _steps_rise(match)


def test_an_llm_error_keeps_the_style_and_the_match_running(app_match, llm) -> None:
    client, match = app_match
    with client.websocket_connect("/ws") as ws:
        ws.receive_json()
        before = _env_style(match)
        llm.fail_next.append(500)
        ws.send_text(json.dumps({"type": "instruct", "text": "Go forward and run down the right."}))
        error = _until(ws, lambda m: m["type"] == "error" and m.get("seq") is not None)
        assert error["team"] == "team_0" and "keeps its style" in error["message"]
        assert _env_style(match) == before
        assert _steps_rise(match)
        # The same instruction, now answered, is applied: the degree table and the style arrive together.
        ws.send_text(json.dumps({"type": "instruct", "text": "Go forward and run down the right."}))
        event = _until(ws, lambda m: m["type"] == "style")
        assert event["degrees"] == {"area_x": 0, "area_y": 2, "shot_type": -1, "move_type": 0}
        assert event["translator"] == "dtp" and event["latency_ms"] > 0
        style = _env_style(match)
        assert (style["area_x_front"], style["area_y_right"], style["move_run"], style["area_y_left"]) == (1, 1, 1, 0)


def test_a_team_may_have_only_a_few_instructions_waiting(tmp_path) -> None:
    answering = threading.Event()

    def held_reply(body: dict) -> str:
        assert answering.wait(30), "the test never released the LLM server"
        return _TABLES["Go forward and run down the right."]

    with LoopbackLLMServer(held_reply) as server:
        translator = DTPTranslator.from_options("grf-single-player", llm=f"openai:m@{server.base_url},retries=0",
                                                cache_dir=tmp_path)
        match = LiveMatch("grf-single-player", load_policy("random", "grf-single-player", seed=0), translator,
                          LiveConfig(speed=4.0))
        with TestClient(create_app(match)) as client, client.websocket_connect("/ws") as ws:
            ws.receive_json()
            for n in range(MAX_PENDING_INSTRUCTIONS + 1):
                ws.send_text(json.dumps({"type": "instruct", "text": f"Instruction number {n}."}))
            error = _until(ws, lambda m: m["type"] == "error")
            assert error["team"] == "team_0" and "still being translated" in error["message"]
            answering.set()
            applied = [_until(ws, lambda m: m["type"] == "style")["instruction"] for _ in range(MAX_PENDING_INSTRUCTIONS)]
            assert applied == [f"Instruction number {n}." for n in range(MAX_PENDING_INSTRUCTIONS)]
            # Once applied, the team may send again.
            ws.send_text(json.dumps({"type": "instruct", "text": "Go forward and run down the right."}))
            assert _until(ws, lambda m: m["type"] in ("style", "error"))["type"] == "style"


def test_pause_resume_speed_and_restart(app_match) -> None:
    client, match = app_match
    with client.websocket_connect("/ws") as ws:
        ws.receive_json()
        ws.send_text('{"type": "pause", "paused": true}')
        _until(ws, lambda m: m["type"] == "frame" and m["paused"])
        assert not _steps_rise(match, 0.6)
        # Styles still change while paused.
        ws.send_text('{"type": "style", "values": {"shot_goal_area": 1}}')
        _until(ws, lambda m: m["type"] == "style")
        assert _env_style(match)["shot_goal_area"] == 1.0
        ws.send_text('{"type": "speed", "value": "max"}')
        ws.send_text('{"type": "pause", "paused": false}')
        frame = _until(ws, lambda m: m["type"] == "frame" and not m["paused"] and m["speed"] == "max")
        episode = frame["episode"]
        ws.send_text('{"type": "restart"}')
        _until(ws, lambda m: m["type"] == "episode" and m["episode"] == episode and not m["ended"])
        frame = _until(ws, lambda m: m["type"] == "frame" and m["episode"] == episode + 1)
        # A restart keeps the coach's style.
        assert frame["teams"]["team_0"]["style"]["shot_goal_area"] == 1.0


def test_only_the_consoles_own_files_are_served(app_match) -> None:
    client, _ = app_match
    for route, media in [("/", "text/html"), ("/console.js", "text/javascript"), ("/console.css", "text/css")]:
        response = client.get(route)
        assert response.status_code == 200 and response.headers["content-type"].startswith(media)
    assert "console.js" in client.get("/").text
    for route in ("/index.html", "/static/console.js", "/../pyproject.toml", "/%2e%2e/pyproject.toml",
                  "/etc/passwd", "/docs", "/openapi.json", "/console.js/x"):
        assert client.get(route).status_code == 404, route


def test_a_page_of_another_origin_cannot_connect(app_match) -> None:
    client, _ = app_match
    with pytest.raises(WebSocketDisconnect) as caught:
        with client.websocket_connect("/ws", headers={"origin": "http://evil.example"}) as ws:
            ws.receive_json()
    assert caught.value.code == 1008
    with client.websocket_connect("/ws", headers={"origin": "http://testserver"}) as ws:
        assert ws.receive_json()["type"] == "meta"


def test_a_localhost_console_answers_loopback_names_only(app_match) -> None:
    _, match = app_match
    app = create_app(match, manage_match=False, allowed_hosts=LOOPBACK_NAMES)
    for base in ("http://127.0.0.1:8000", "http://localhost:8000", "http://[::1]:8000"):
        assert TestClient(app, base_url=base).get("/").status_code == 200, base
    # A site that points its own name at 127.0.0.1 (DNS rebinding) is not answered.
    client = TestClient(app, base_url="http://127.0.0.1:8000")
    assert client.get("/", headers={"host": "evil.example:8000"}).status_code == 400
    with client.websocket_connect("ws://127.0.0.1:8000/ws", headers={"origin": "http://127.0.0.1:8000"}) as ws:
        assert ws.receive_json()["type"] == "meta"


def test_only_loopback_hosts_are_quiet() -> None:
    assert [is_loopback(h) for h in ("127.0.0.1", "localhost", "::1", "127.0.0.2")] == [True] * 4
    assert [is_loopback(h) for h in ("0.0.0.0", "::", "192.168.1.20", "example.org")] == [False] * 4


# ------------------------------------------------------------------ a real browser
def _artifact(path: Path) -> None:
    folder = os.environ.get("LCMSP_ARTIFACTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(folder) / path.name)


class _Server:
    """``lcmsp serve``'s server for ``match`` on a free loopback port, in a thread."""

    def __init__(self, match: LiveMatch) -> None:
        self.match = match
        self.server = serve(match, host="127.0.0.1", port=0)
        self.thread = threading.Thread(target=self.server.run, name="console-server", daemon=True)

    def __enter__(self) -> "_Server":
        self.thread.start()
        deadline = time.monotonic() + 180
        while not self.server.started:
            assert self.thread.is_alive() and time.monotonic() < deadline, "the console server did not start"
            time.sleep(0.1)
        port = self.server.servers[0].sockets[0].getsockname()[1]
        self.url = f"http://127.0.0.1:{port}/"
        return self

    def __exit__(self, *exc_info) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)


@pytest.fixture(scope="module")
def browser():
    from selenium import webdriver

    assert Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists(), \
        "the browser tests need Debian's chromium and chromium-driver (scripts/setup.sh installs them)"
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for argument in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                     "--window-size=1400,1100", "--disable-extensions"):
        options.add_argument(argument)
    driver = webdriver.Chrome(options=options, service=webdriver.ChromeService(executable_path=CHROMEDRIVER))
    driver.set_script_timeout(30)
    yield driver
    driver.quit()


def _wait(predicate, timeout_s: float = 30.0, what: str = "the page"):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"{what} did not happen within {timeout_s:.0f} s")


def _text(driver, element_id: str) -> str:
    return driver.execute_script(f"return document.getElementById({element_id!r})?.textContent ?? ''")


def _step(driver) -> int:
    text = _text(driver, "step")
    return int(text) if text.isdigit() else -1


def _canvas(driver) -> str:
    return driver.execute_script("return document.getElementById('view').toDataURL()")


def _checked(driver, element_id: str) -> bool:
    return bool(driver.execute_script(f"return document.getElementById({element_id!r})?.checked"))


@pytest.fixture(scope="module")
def football_console():
    from lcmsp.translator import make_translator
    from marl.shipped import find_shipped_policy

    shipped = find_shipped_policy("grf-single-player")
    policy = load_policy(str(shipped) if shipped else "random", "grf-single-player", seed=0)
    translator = make_translator("talar", scenario="grf-single-player")
    with _Server(LiveMatch("grf-single-player", policy, translator, LiveConfig(speed=2.0))) as server:
        yield server


@pytest.mark.slow
def test_browser_watches_and_steers_a_football_match(browser, football_console, tmp_path) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    match = football_console.server.config.app.state.match  # the app's own state, as the server runs it
    browser.get(football_console.url)
    _wait(lambda: _step(browser) > 0, what="the first frame")
    # The canvas is redrawn as the match goes on.
    first = _canvas(browser)
    _wait(lambda: _canvas(browser) != first, 10, "a redrawn canvas")

    # A typed instruction, translated by TALAR, changes the shown style and the env's style.
    assert not _checked(browser, "option-team_0-area_y_left")
    box = browser.find_element(By.ID, "instruction-team_0")
    box.send_keys("dribble down the left wing", Keys.ENTER)
    _wait(lambda: _checked(browser, "option-team_0-area_y_left") and _checked(browser, "option-team_0-move_dribble"),
          what="the translated style on the page")
    style = SINGLE.to_dict(match.env.style("team_0_player_0"))
    assert (style["area_y_left"], style["move_dribble"], style["area_y_centre"], style["move_run"]) == (1, 1, 0, 0)
    assert "left wing" in _text(browser, "reasoning-team_0")
    assert "dribble down the left wing" in _text(browser, "log")

    # An option toggle does the same (the football specs have Bool options only; highway's sliders are below).
    browser.find_element(By.ID, "option-team_0-area_x_front").click()
    _wait(lambda: SINGLE.to_dict(match.env.style("team_0_player_0"))["area_x_front"] == 1.0, 10, "the toggle's style")
    time.sleep(2)  # past the page's hold on a clicked group: what it shows now is the server's style
    assert _checked(browser, "option-team_0-area_x_front") and not _checked(browser, "option-team_0-area_x-none")
    shot = tmp_path / "console-football.png"
    browser.save_screenshot(str(shot))
    assert shot.stat().st_size > 10_000
    _artifact(shot)

    # Bad instructions show their error while the match goes on.
    box.clear()
    box.send_keys(Keys.ENTER)
    _wait(lambda: "empty" in _text(browser, "error-team_0"), 10, "the empty-instruction error")
    box.send_keys("run " * 100, Keys.ENTER)
    _wait(lambda: "characters long" in _text(browser, "error-team_0"), 10, "the over-long-instruction error")
    step = _step(browser)
    episode = _text(browser, "episode")
    _wait(lambda: _step(browser) > step or _text(browser, "episode") != episode, 10, "the step counter rising")
    assert SINGLE.to_dict(match.env.style("team_0_player_0"))["area_y_left"] == 1.0

    shot = tmp_path / "console-football-errors.png"
    browser.save_screenshot(str(shot))
    _artifact(shot)

    # A second tab watches the same match; closing it costs the match nothing.
    first_tab = browser.current_window_handle
    browser.switch_to.new_window("tab")
    browser.get(football_console.url)
    _wait(lambda: _step(browser) > 0, what="the second tab's first frame")
    assert _checked(browser, "option-team_0-area_y_left")
    browser.close()
    browser.switch_to.window(first_tab)
    steps = match.steps_played
    _wait(lambda: match.steps_played > steps + 5, 10, "the match going on after a tab closed")


@pytest.mark.slow
def test_browser_steers_a_highway_drive_with_a_slider(browser, tmp_path) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    from lcmsp.translator import make_translator

    translator = make_translator("talar", scenario="highway")
    match = LiveMatch("highway", load_policy("random", "highway", seed=0), translator, LiveConfig(speed=2.0))
    with _Server(match) as server:
        browser.get(server.url)
        _wait(lambda: _step(browser) > 0, what="the first frame")
        first = _canvas(browser)
        _wait(lambda: _canvas(browser) != first, 10, "a redrawn road")
        slider = browser.find_element(By.ID, "slider-ego-speed")
        for _ in range(4):
            slider.send_keys(Keys.RIGHT)  # 0.5 -> 0.7 in steps of 0.05
        _wait(lambda: abs(float(match.env.style()[HIGHWAY.index("speed")]) - 0.7) < 1e-6, 10, "the slider's style")
        _wait(lambda: _text(browser, "value-ego-speed") == "0.70", 10, "the slider's value on the page")
        # Sent by hand, an out-of-range value is refused on the page and changes nothing.
        browser.execute_script("window.__send = (m) => { const s = new WebSocket(`ws://${location.host}/ws`);"
                               " s.onopen = () => s.send(JSON.stringify(m)); s.onmessage = (e) => {"
                               " const d = JSON.parse(e.data); if (d.type === 'error') window.__error = d.message; }; };"
                               "window.__send({type: 'style', team: 'ego', values: {speed: 2}});")
        _wait(lambda: browser.execute_script("return window.__error"), 10, "the refusal")
        assert "outside [0, 1]" in browser.execute_script("return window.__error")
        assert abs(float(match.env.style()[HIGHWAY.index("speed")]) - 0.7) < 1e-6
        shot = tmp_path / "console-highway.png"
        browser.save_screenshot(str(shot))
        _artifact(shot)

