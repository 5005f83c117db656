"""A client for the Anthropic messages API, on the official ``anthropic`` SDK.

System messages go into the request's top-level ``system`` field, as the API
requires; the reply is the concatenation of the answer's text blocks. The key
is read from an environment variable at each request and kept in no
attribute (see :mod:`lcmsp.llm.sdk`); the SDK sets the API version header.
"""

from __future__ import annotations

from typing import Mapping, Sequence

from lcmsp.llm.base import LLMError
from lcmsp.llm.sdk import RequestPolicy, SDKChatClient

ANTHROPIC_BASE_URL = "https://api.anthropic.com"
ANTHROPIC_KEY_ENV = "ANTHROPIC_API_KEY"
DEFAULT_MAX_TOKENS = 2048  # the API insists on a limit


class AnthropicClient(SDKChatClient):
    """Claude models through the messages API (the :class:`~lcmsp.llm.base.LLMClient` protocol)."""

    def __init__(
        self,
        model: str,
        base_url: str = ANTHROPIC_BASE_URL,
        api_key_env: str = ANTHROPIC_KEY_ENV,
        policy: RequestPolicy = RequestPolicy(),
    ) -> None:
        super().__init__(model, base_url, api_key_env, policy)

    def chat(
        self,
        messages: Sequence[Mapping[str, str]],
        *,
        temperature: float = 0.0,
        max_tokens: int | None = None,
    ) -> str:
        """Send ``messages`` and return the model's reply text."""
        try:
            import anthropic
        except ImportError as error:
            raise LLMError("the anthropic SDK is not installed: pip install -e '.[llm]'") from error
        key = self._api_key()
        if not key:
            raise LLMError(f"the Anthropic API needs a key: set the environment variable {self.api_key_env}")
        system = "\n\n".join(m["content"] for m in messages if m["role"] == "system")
        turns = [{"role": m["role"], "content": m["content"]} for m in messages if m["role"] != "system"]
        options: dict = {"system": system} if system else {}
        url = f"{self.base_url}/v1/messages"
        client = anthropic.Anthropic(api_key=key, base_url=self.base_url, timeout=self.policy.timeout_s,
                                     max_retries=self.policy.retries)
        try:
            with client:
                # This SDK's create() has no temperature argument; the API still reads the field.
                reply = client.messages.create(model=self.model, messages=turns,
                                               max_tokens=max_tokens or DEFAULT_MAX_TOKENS,
                                               extra_body={"temperature": temperature}, **options)
        except anthropic.APIError as error:
            raise self._error(error, url, key) from None
        text = "".join(block.text for block in reply.content if getattr(block, "type", None) == "text")
        if not text.strip():
            raise LLMError(f"{url} sent no text (stop_reason={reply.stop_reason!r})")
        return text
