"""The reply cache and recorded transcripts."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lcmsp.llm.base import LLMError
from lcmsp.llm.cache import CacheKey, ReplyCache, default_cache_dir, normalise_instruction
from lcmsp.llm.loopback import LoopbackLLMServer
from lcmsp.llm.replay import RecordingClient, ReplayClient
from lcmsp.llm.spec import make_client

KEY = CacheKey("highway", "dtp-1/highway-v1", "tiny-model", "drive fast")


def test_put_then_get(tmp_path: Path) -> None:
    cache = ReplyCache(tmp_path)
    assert cache.get(KEY) is None
    path = cache.put(KEY, ["first answer", "repaired answer"])
    assert path.is_file() and path.is_relative_to(tmp_path)
    assert cache.get(KEY) == ["first answer", "repaired answer"]
    assert ReplyCache(tmp_path).get(KEY) == ["first answer", "repaired answer"]  # survives a restart


@pytest.mark.parametrize("field", ["scenario", "prompt_version", "model", "instruction"])
def test_every_key_field_matters(tmp_path: Path, field: str) -> None:
    cache = ReplyCache(tmp_path)
    cache.put(KEY, ["answer"])
    other = CacheKey(**{**KEY.__dict__, field: "something else"})
    assert cache.get(other) is None


def test_damaged_entry_counts_as_absent(tmp_path: Path) -> None:
    cache = ReplyCache(tmp_path)
    cache.put(KEY, ["answer"]).write_text("{not json", encoding="utf-8")
    assert cache.get(KEY) is None


def test_instruction_whitespace_is_normalised() -> None:
    assert normalise_instruction("  drive \n fast  ") == "drive fast"


def test_default_dir_follows_the_environment(monkeypatch, tmp_path: Path) -> None:
    monkeypatch.setenv("LCMSP_CACHE_DIR", str(tmp_path / "c"))
    assert default_cache_dir() == tmp_path / "c"
    monkeypatch.delenv("LCMSP_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "lcmsp" / "llm"


def _numbered_echo(body: dict) -> str:
    """The loopback LLM's answer: the last message, numbered by the requests so far."""
    _numbered_echo.calls += 1
    return f"{_numbered_echo.calls}: {body['messages'][-1]['content']}"


def test_recording_then_replay_reproduces_answers_in_order(tmp_path: Path) -> None:
    transcript = tmp_path / "t.jsonl"
    first = [{"role": "user", "content": "a"}]
    second = [{"role": "user", "content": "b"}]
    _numbered_echo.calls = 0
    with LoopbackLLMServer(_numbered_echo) as server:
        recorder = RecordingClient(make_client(f"openai:echo-1@{server.base_url},retries=0"), transcript)
        answers = [recorder.chat(first), recorder.chat(second), recorder.chat(first)]
    assert answers == ["1: a", "2: b", "3: a"]
    entries = [json.loads(line) for line in transcript.read_text().splitlines()]
    assert [e["reply"] for e in entries] == answers and entries[0]["model"] == "echo-1"

    replay = ReplayClient(transcript)
    assert replay.model == "echo-1"
    assert [replay.chat(first), replay.chat(second), replay.chat(first), replay.chat(first)] == [
        "1: a", "2: b", "3: a", "3: a"]  # recorded order, then the last one repeats
    with pytest.raises(LLMError, match="no reply recorded for this request"):
        replay.chat([{"role": "user", "content": "never asked"}])


def test_bad_transcript_line_is_named(tmp_path: Path) -> None:
    transcript = tmp_path / "t.jsonl"
    transcript.write_text('{"model": "m", "messages": [], "reply": "x"}\n{"oops": 1}\n')
    with pytest.raises(ValueError, match="line 2 is not a transcript entry"):
        ReplayClient(transcript)
