"""A client for the Anthropic messages API (``POST {base_url}/v1/messages``).

System messages go into the request's top-level ``system`` field, as the API
requires; the reply is the concatenation of the answer's text blocks. The key
is read from an environment variable at each request (header ``x-api-key``)
and kept in no attribute.
"""

from __future__ import annotations

from typing import Mapping, Sequence

from lcmsp.llm.base import LLMError
from lcmsp.llm.retry import RetryPolicy
from lcmsp.llm.transport import HTTPChatClient

ANTHROPIC_BASE_URL = "https://api.anthropic.com"
ANTHROPIC_KEY_ENV = "ANTHROPIC_API_KEY"
ANTHROPIC_VERSION = "2023-06-01"
DEFAULT_MAX_TOKENS = 2048  # the API insists on a limit


class AnthropicClient(HTTPChatClient):
    """Claude models through the messages API (the :class:`~lcmsp.llm.base.LLMClient` protocol)."""

    def __init__(
        self,
        model: str,
        base_url: str = ANTHROPIC_BASE_URL,
        api_key_env: str = ANTHROPIC_KEY_ENV,
        retry: RetryPolicy = RetryPolicy(),
    ) -> None:
        super().__init__(model, base_url, api_key_env, retry)

    def chat(
        self,
        messages: Sequence[Mapping[str, str]],
        *,
        temperature: float = 0.0,
        max_tokens: int | None = None,
    ) -> str:
        """Send ``messages`` and return the model's reply text."""
        key = self._api_key()
        if not key:
            raise LLMError(f"the Anthropic API needs a key: set the environment variable {self.api_key_env}")
        system = "\n\n".join(m["content"] for m in messages if m["role"] == "system")
        turns = [{"role": m["role"], "content": m["content"]} for m in messages if m["role"] != "system"]
        body: dict = {
            "model": self.model,
            "messages": turns,
            "max_tokens": max_tokens or DEFAULT_MAX_TOKENS,
            "temperature": temperature,
        }
        if system:
            body["system"] = system
        headers = {"x-api-key": key, "anthropic-version": ANTHROPIC_VERSION}
        url = f"{self.base_url}/v1/messages"
        payload = self._post(url, body, headers, key, f"Anthropic message with {self.model}")
        blocks = payload.get("content") if isinstance(payload, dict) else None
        if not isinstance(blocks, list):
            raise LLMError(f"{url} answered without a content list; is it the Anthropic messages API?")
        text = "".join(b.get("text", "") for b in blocks if isinstance(b, dict) and b.get("type") == "text")
        if not text.strip():
            raise LLMError(f"{url} sent no text (stop_reason={payload.get('stop_reason')!r})")
        return text
