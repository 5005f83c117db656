"""The --llm SPEC syntax."""

from __future__ import annotations

import pytest

from lcmsp.llm.anthropic import AnthropicClient
from lcmsp.llm.openai_compat import OpenAICompatClient
from lcmsp.llm.spec import LLM_ENV, LLMSpec, make_client, parse_llm_spec, resolve_spec


@pytest.mark.parametrize(
    "text, expected",
    [
        ("openai:gpt-4o", LLMSpec("openai", "gpt-4o")),
        ("openai:my-model@http://127.0.0.1:8000/v1", LLMSpec("openai", "my-model", "http://127.0.0.1:8000/v1")),
        ("ollama:llama3.1:8b", LLMSpec("ollama", "llama3.1:8b")),
        ("vllm:Qwen/Qwen2.5-7B-Instruct,timeout=30,retries=1",
         LLMSpec("vllm", "Qwen/Qwen2.5-7B-Instruct", None, {"timeout": "30", "retries": "1"})),
        ("anthropic:claude-x@20240620", LLMSpec("anthropic", "claude-x@20240620")),
        ("anthropic:claude-x@https://proxy.example/anthropic,key_env=PROXY_KEY",
         LLMSpec("anthropic", "claude-x", "https://proxy.example/anthropic", {"key_env": "PROXY_KEY"})),
        ("transformers:/models/a,b/tiny,device=cpu", LLMSpec("transformers", "/models/a,b/tiny", None, {"device": "cpu"})),
        ("replay:runs/transcript.jsonl", LLMSpec("replay", "runs/transcript.jsonl")),
        ("  OpenAI:gpt-4o  ", LLMSpec("openai", "gpt-4o")),
    ],
)
def test_parse(text: str, expected: LLMSpec) -> None:
    assert parse_llm_spec(text) == expected


def test_str_round_trips() -> None:
    text = "openai:m@http://127.0.0.1:8000/v1,key_env=K,timeout=5"
    assert str(parse_llm_spec(text)) == text
    assert parse_llm_spec(str(parse_llm_spec(text))) == parse_llm_spec(text)


@pytest.mark.parametrize(
    "text, problem",
    [
        ("gpt-4o", "no KIND: prefix"),
        ("chatgpt:gpt-4o", "unknown kind 'chatgpt'"),
        ("openai:", "needs a model name"),
        ("transformers:", "needs a folder"),
        ("replay:   ", "needs a transcript file"),
        ("replay:t.jsonl,timeout=3", "option 'timeout' does not apply to replay"),
    ],
)
def test_bad_specs_say_what_is_wrong_and_what_to_write(text: str, problem: str) -> None:
    with pytest.raises(ValueError, match=problem) as raised:
        parse_llm_spec(text)
    assert "KIND:MODEL[@BASE_URL]" in str(raised.value)


def test_environment_default(monkeypatch) -> None:
    monkeypatch.setenv(LLM_ENV, "vllm:m")
    assert resolve_spec(None) == LLMSpec("vllm", "m")
    assert resolve_spec("openai:x") == LLMSpec("openai", "x")
    monkeypatch.delenv(LLM_ENV)
    with pytest.raises(ValueError, match=f"pass --llm SPEC or set {LLM_ENV}"):
        resolve_spec(None)


def test_clients_get_their_defaults_and_options() -> None:
    local = make_client("ollama:llama3:8b,timeout=7,retries=0")
    assert isinstance(local, OpenAICompatClient)
    assert local.base_url == "http://127.0.0.1:11434/v1" and local.model == "llama3:8b"
    assert local.api_key_env is None and not local.require_key  # a local server gets no key by default
    assert (local.policy.timeout_s, local.policy.retries) == (7.0, 0)
    official = make_client("openai:gpt-4o")
    assert official.require_key and official.api_key_env == "OPENAI_API_KEY"
    assert not make_client("openai:m@http://127.0.0.1:9/v1").require_key
    claude = make_client("anthropic:claude-x,key_env=MY_KEY")
    assert isinstance(claude, AnthropicClient) and claude.api_key_env == "MY_KEY"


def test_bad_option_values_are_rejected() -> None:
    with pytest.raises(ValueError, match="timeout='soon' must be a float"):
        make_client("vllm:m,timeout=soon")
    with pytest.raises(ValueError, match="must not be negative"):
        make_client("vllm:m,retries=-1")
    with pytest.raises(ValueError, match="option 'backoff' is gone: the SDK's own back-off applies"):
        make_client("vllm:m,backoff=0.5")
    with pytest.raises(ValueError, match="does not exist"):
        make_client("replay:/nonexistent/transcript.jsonl")
