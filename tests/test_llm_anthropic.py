"""The Anthropic client (on the anthropic SDK) against a loopback server speaking /v1/messages."""

from __future__ import annotations

import logging

import pytest

from lcmsp.llm.anthropic import AnthropicClient
from lcmsp.llm.base import LLMError
from lcmsp.llm.loopback import LoopbackLLMServer
from lcmsp.llm.sdk import RequestPolicy

FAST = RequestPolicy(timeout_s=5, retries=1)
SECRET = "sk-ant-test-abcdef0123456789"
MESSAGES = [{"role": "system", "content": "You translate."}, {"role": "user", "content": "full defence!"}]


def test_messages_request_and_reply(monkeypatch) -> None:
    monkeypatch.setenv("TEST_ANTHROPIC_KEY", SECRET)
    with LoopbackLLMServer(lambda body: "table: " + body["messages"][-1]["content"], api_key=SECRET) as server:
        client = AnthropicClient("claude-test", server.root_url, "TEST_ANTHROPIC_KEY", FAST)
        assert client.chat(MESSAGES, max_tokens=300) == "table: full defence!"
    (request,) = server.requests
    assert request.path == "/v1/messages"
    # the SDK sends the key as a bearer token (older ones as x-api-key) and its API version
    bearer = request.headers.get("authorization", "").removeprefix("Bearer ")
    assert SECRET in (request.headers.get("x-api-key"), bearer)
    assert request.headers["anthropic-version"] and request.headers["user-agent"].startswith("Anthropic/Python")
    assert request.body["temperature"] == 0.0
    # the system prompt moves to the top-level field; only user/assistant turns remain
    assert request.body["system"] == "You translate."
    assert request.body["messages"] == [{"role": "user", "content": "full defence!"}]
    assert request.body["max_tokens"] == 300 and request.body["model"] == "claude-test"


def test_default_max_tokens_is_sent(monkeypatch) -> None:
    monkeypatch.setenv("TEST_ANTHROPIC_KEY", SECRET)
    with LoopbackLLMServer("ok") as server:
        AnthropicClient("c", server.root_url, "TEST_ANTHROPIC_KEY", FAST).chat(MESSAGES)
    assert isinstance(server.requests[0].body["max_tokens"], int)


def test_missing_key_names_the_variable(monkeypatch) -> None:
    monkeypatch.delenv("TEST_ANTHROPIC_KEY", raising=False)
    with LoopbackLLMServer("ok") as server:
        with pytest.raises(LLMError, match="set the environment variable TEST_ANTHROPIC_KEY"):
            AnthropicClient("c", server.root_url, "TEST_ANTHROPIC_KEY", FAST).chat(MESSAGES)
    assert server.requests == []


def test_rejected_key_is_redacted(monkeypatch, caplog) -> None:
    caplog.set_level(logging.DEBUG)
    monkeypatch.setenv("TEST_ANTHROPIC_KEY", SECRET)
    with LoopbackLLMServer("ok", api_key="sk-ant-right") as server:
        with pytest.raises(LLMError) as raised:
            AnthropicClient("c", server.root_url, "TEST_ANTHROPIC_KEY", FAST).chat(MESSAGES)
    assert "HTTP 401" in str(raised.value) and "$TEST_ANTHROPIC_KEY" in str(raised.value)
    assert SECRET not in str(raised.value) and SECRET not in caplog.text
    assert "[redacted]" in str(raised.value)  # the server echoed the key; the client blanked it


def test_overload_is_retried(monkeypatch) -> None:
    monkeypatch.setenv("TEST_ANTHROPIC_KEY", SECRET)
    with LoopbackLLMServer("after retry") as server:
        server.fail_next = [529]
        assert AnthropicClient("c", server.root_url, "TEST_ANTHROPIC_KEY", FAST).chat(MESSAGES) == "after retry"
    assert len(server.requests) == 2
