"""The OpenAI-compatible client (on the openai SDK) against a loopback server speaking /v1/chat/completions."""

from __future__ import annotations

import logging
import socket
import threading

import pytest

from lcmsp.llm.base import LLMError
from lcmsp.llm.loopback import LoopbackLLMServer
from lcmsp.llm.openai_compat import OpenAICompatClient
from lcmsp.llm.sdk import RequestPolicy

FAST = RequestPolicy(timeout_s=5, retries=2)
MESSAGES = [{"role": "system", "content": "be brief"}, {"role": "user", "content": "hello"}]
SECRET = "sk-test-0123456789abcdef"


def test_request_follows_the_protocol_and_reply_is_returned(monkeypatch) -> None:
    monkeypatch.setenv("TEST_OPENAI_KEY", SECRET)
    with LoopbackLLMServer(lambda body: f"echo {body['messages'][-1]['content']}", api_key=SECRET) as server:
        client = OpenAICompatClient("tiny-model", server.base_url, "TEST_OPENAI_KEY", FAST)
        assert client.chat(MESSAGES, temperature=0.3, max_tokens=50) == "echo hello"
    (request,) = server.requests
    assert request.path == "/v1/chat/completions"
    assert request.headers["authorization"] == f"Bearer {SECRET}"
    assert request.body == {"model": "tiny-model", "messages": MESSAGES, "temperature": 0.3, "max_tokens": 50}
    assert request.headers["user-agent"].startswith("OpenAI/Python")  # the official SDK sent it


def test_no_key_sends_no_authorization_header(monkeypatch) -> None:
    monkeypatch.delenv("TEST_OPENAI_KEY", raising=False)
    with LoopbackLLMServer("hi") as server:
        OpenAICompatClient("m", server.base_url, "TEST_OPENAI_KEY", FAST).chat(MESSAGES)
    assert "authorization" not in server.requests[0].headers


def test_transient_failures_are_retried() -> None:
    with LoopbackLLMServer("finally") as server:
        server.fail_next = [503, 429]
        assert OpenAICompatClient("m", server.base_url, None, FAST).chat(MESSAGES) == "finally"
    assert len(server.requests) == 3


def test_retries_give_up_with_the_count() -> None:
    with LoopbackLLMServer("never") as server:
        server.fail_next = [500, 502, 503]
        with pytest.raises(LLMError, match=r"HTTP 503: canned failure 503 \(tried 3 times\)"):
            OpenAICompatClient("m", server.base_url, None, FAST).chat(MESSAGES)
    assert len(server.requests) == 3


def test_wrong_key_is_not_retried_and_never_shown(monkeypatch, caplog) -> None:
    caplog.set_level(logging.DEBUG)
    monkeypatch.setenv("TEST_OPENAI_KEY", SECRET)
    with LoopbackLLMServer("hi", api_key="sk-the-right-one") as server:
        client = OpenAICompatClient("m", server.base_url, "TEST_OPENAI_KEY", FAST)
        with pytest.raises(LLMError) as raised:
            client.chat(MESSAGES)
    assert len(server.requests) == 1
    message = str(raised.value)
    assert "HTTP 401" in message and "TEST_OPENAI_KEY" in message and "tried" not in message
    assert SECRET not in message and SECRET not in repr(client) and SECRET not in caplog.text
    assert "[redacted]" in message  # the server echoed the key; the client blanked it


def test_time_out_is_retried_then_reported() -> None:
    released = threading.Event()  # the server answers nothing until the client has given up twice

    def never_in_time(body: dict) -> str:
        released.wait(30)
        return "too late"

    with LoopbackLLMServer(never_in_time) as server:
        client = OpenAICompatClient("m", server.base_url, None, RequestPolicy(timeout_s=0.3, retries=1))
        try:
            with pytest.raises(LLMError, match=r"did not answer within 0.3 s \(tried 2 times\)"):
                client.chat(MESSAGES)
        finally:
            released.set()
    assert len(server.requests) == 2


def test_unreachable_server_is_a_clear_error() -> None:
    # A port held by a socket that never listens: connections are refused, and no other process can take it meanwhile.
    with socket.socket() as closed:
        closed.bind(("127.0.0.1", 0))
        url = f"http://127.0.0.1:{closed.getsockname()[1]}/v1"
        client = OpenAICompatClient("m", url, None, RequestPolicy(timeout_s=1, retries=0))
        with pytest.raises(LLMError, match=r"cannot reach http://127\.0\.0\.1:\d+/v1/chat/completions: .*tried 1 time\)"):
            client.chat(MESSAGES)


def test_official_endpoint_requires_a_key(monkeypatch) -> None:
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    client = OpenAICompatClient("gpt-4o", require_key=True)
    with pytest.raises(LLMError, match="set the environment variable OPENAI_API_KEY"):
        client.chat(MESSAGES)


def test_wrong_path_hints_at_the_base_url() -> None:
    with LoopbackLLMServer("x") as server:
        client = OpenAICompatClient("m", server.root_url + "/api", None, FAST)
        with pytest.raises(LLMError, match="HTTP 404.*check the base URL"):
            client.chat(MESSAGES)
