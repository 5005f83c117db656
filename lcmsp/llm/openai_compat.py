"""A client for OpenAI-compatible chat-completion servers.

One protocol covers OpenAI itself and the local servers that copy it: Ollama,
vLLM, llama.cpp's ``llama-server`` and LM Studio. The request is
``POST {base_url}/chat/completions``; the answer's text is
``choices[0].message.content``.

The API key is read from an environment variable at each request and kept in
no attribute, so it cannot leak through ``repr``, logs or pickles. Local
servers need no key: without one, no ``Authorization`` header is sent.
"""

from __future__ import annotations

from typing import Mapping, Sequence

from lcmsp.llm.base import LLMError
from lcmsp.llm.retry import RetryPolicy
from lcmsp.llm.transport import HTTPChatClient

OPENAI_BASE_URL = "https://api.openai.com/v1"
OPENAI_KEY_ENV = "OPENAI_API_KEY"


class OpenAICompatClient(HTTPChatClient):
    """Chat completions over HTTP (the :class:`~lcmsp.llm.base.LLMClient` protocol)."""

    def __init__(
        self,
        model: str,
        base_url: str = OPENAI_BASE_URL,
        api_key_env: str | None = OPENAI_KEY_ENV,
        retry: RetryPolicy = RetryPolicy(),
        require_key: bool = False,
    ) -> None:
        super().__init__(model, base_url, api_key_env, retry)
        self.require_key = require_key

    def chat(
        self,
        messages: Sequence[Mapping[str, str]],
        *,
        temperature: float = 0.0,
        max_tokens: int | None = None,
    ) -> str:
        """Send ``messages`` and return the model's reply text."""
        key = self._api_key()
        if self.require_key and not key:
            raise LLMError(f"{self.base_url} needs an API key: set the environment variable {self.api_key_env}")
        headers = {"Authorization": f"Bearer {key}"} if key else {}
        body: dict = {"model": self.model, "messages": [dict(m) for m in messages], "temperature": temperature}
        if max_tokens is not None:
            body["max_tokens"] = max_tokens
        url = f"{self.base_url}/chat/completions"
        payload = self._post(url, body, headers, key, f"chat completion with {self.model} at {self.base_url}")
        return _reply_text(payload, url)


def _reply_text(payload: dict, url: str) -> str:
    try:
        choice = payload["choices"][0]
        content = choice["message"]["content"]
    except (KeyError, IndexError, TypeError):
        raise LLMError(f"{url} answered without choices[0].message.content; is it an OpenAI-compatible server?") from None
    if isinstance(content, list):  # some servers send content parts
        content = "".join(part.get("text", "") for part in content if isinstance(part, dict))
    if not isinstance(content, str) or not content.strip():
        reason = choice.get("finish_reason") if isinstance(choice, dict) else None
        raise LLMError(f"{url} sent an empty reply (finish_reason={reason!r})")
    return content
