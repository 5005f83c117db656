"""A client for OpenAI-compatible chat-completion servers, on the official ``openai`` SDK.

One protocol covers OpenAI itself and the local servers that copy it: Ollama,
vLLM, llama.cpp's ``llama-server`` and LM Studio. The request is
``client.chat.completions.create`` (``POST {base_url}/chat/completions``); the
answer's text is ``choices[0].message.content``.

The API key is read from an environment variable at each request and kept in
no attribute (see :mod:`lcmsp.llm.sdk`). Local servers need no key: without
one, no ``Authorization`` header is sent.
"""

from __future__ import annotations

from typing import Mapping, Sequence

from lcmsp.llm.base import LLMError
from lcmsp.llm.sdk import RequestPolicy, SDKChatClient

OPENAI_BASE_URL = "https://api.openai.com/v1"
OPENAI_KEY_ENV = "OPENAI_API_KEY"
_NO_KEY = "no-key"  # the SDK insists on a key; the Authorization header it would carry is omitted


class OpenAICompatClient(SDKChatClient):
    """Chat completions (the :class:`~lcmsp.llm.base.LLMClient` protocol)."""

    def __init__(
        self,
        model: str,
        base_url: str = OPENAI_BASE_URL,
        api_key_env: str | None = OPENAI_KEY_ENV,
        policy: RequestPolicy = RequestPolicy(),
        require_key: bool = False,
    ) -> None:
        super().__init__(model, base_url, api_key_env, policy)
        self.require_key = require_key

    def chat(
        self,
        messages: Sequence[Mapping[str, str]],
        *,
        temperature: float = 0.0,
        max_tokens: int | None = None,
    ) -> str:
        """Send ``messages`` and return the model's reply text."""
        try:
            import openai
        except ImportError as error:
            raise LLMError("the openai SDK is not installed: pip install -e '.[llm]'") from error
        key = self._api_key()
        if self.require_key and not key:
            raise LLMError(f"{self.base_url} needs an API key: set the environment variable {self.api_key_env}")
        client = openai.OpenAI(api_key=key or _NO_KEY, base_url=self.base_url, timeout=self.policy.timeout_s,
                               max_retries=self.policy.retries)
        url = f"{self.base_url}/chat/completions"
        options: dict = {"extra_headers": {"Authorization": openai.omit}} if not key else {}
        if max_tokens is not None:
            options["max_tokens"] = max_tokens
        try:
            with client:
                completion = client.chat.completions.create(
                    model=self.model, messages=[dict(m) for m in messages], temperature=temperature, **options)
        except openai.APIError as error:
            raise self._error(error, url, key) from None
        return _reply_text(completion, url)


def _reply_text(completion, url: str) -> str:
    choices = getattr(completion, "choices", None)
    message = getattr(choices[0], "message", None) if choices else None
    if message is None:
        raise LLMError(f"{url} answered without choices[0].message; is it an OpenAI-compatible server?")
    content = message.content
    if isinstance(content, list):  # some servers send content parts
        content = "".join(part.get("text", "") for part in content if isinstance(part, dict))
    if not isinstance(content, str) or not content.strip():
        raise LLMError(f"{url} sent an empty reply (finish_reason={choices[0].finish_reason!r})")
    return content
