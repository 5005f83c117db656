"""What the SDK-backed clients add to the official ``openai`` and ``anthropic`` SDKs.

The SDKs send the requests, retry what may pass on its own (time-outs,
refused connections, HTTP 408/409/429/5xx, with exponential back-off and the
server's ``Retry-After``) and raise typed errors. What they do not do, and
this module does:

* read the API key from an environment variable at each request and keep it
  in no attribute (an SDK client is built per request and dropped), so it
  cannot leak through ``repr``, logs or pickles;
* turn an SDK error into one :class:`~lcmsp.llm.base.LLMError` sentence that
  names the URL, the tries made and a hint (the key's variable on a 401, the
  base URL on a 404), with every secret blanked out, because some servers
  echo the key they were given in their error body.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterable

from lcmsp.llm.base import LLMError

_REDACTED = "[redacted]"
# What both SDKs retry (their _should_retry): these statuses, connection errors and time-outs.
_RETRIED_STATUSES = (408, 409, 429)


@dataclass(frozen=True)
class RequestPolicy:
    """How long one request may take and how often the SDK retries it."""

    timeout_s: float = 60.0
    """Time-out of one HTTP request, in seconds."""
    retries: int = 2
    """Further tries after a transient failure (the SDK waits 0.5 s, 1 s, ... up to 8 s, or ``Retry-After``)."""

    def __post_init__(self) -> None:
        if self.timeout_s <= 0:
            raise ValueError(f"timeout must be positive seconds, got {self.timeout_s}")
        if self.retries < 0:
            raise ValueError(f"retries must be 0 or more, got {self.retries}")


def redact(text: str, secrets: Iterable[str | None]) -> str:
    """``text`` with every non-empty secret replaced by a marker."""
    for secret in secrets:
        if secret:
            text = text.replace(secret, _REDACTED)
    return text


class SDKChatClient:
    """What the SDK clients share: endpoint checks, a key-free ``repr``, the key read per request, error sentences."""

    def __init__(self, model: str, base_url: str, api_key_env: str | None, policy: RequestPolicy) -> None:
        if not model:
            raise ValueError(f"{type(self).__name__} needs a model name (the part after KIND: in --llm)")
        if not base_url.startswith(("http://", "https://")):
            raise ValueError(f"base URL {base_url!r} must start with http:// or https://")
        self.model = model
        self.base_url = base_url.rstrip("/")
        self.api_key_env = api_key_env
        self.policy = policy

    def __repr__(self) -> str:
        return f"{type(self).__name__}(model={self.model!r}, base_url={self.base_url!r}, api_key_env={self.api_key_env!r})"

    def _api_key(self) -> str | None:
        """The key, read now from the environment and never stored."""
        return os.environ.get(self.api_key_env) if self.api_key_env else None

    def _error(self, error: Exception, url: str, key: str | None) -> LLMError:
        """An SDK exception (``APIStatusError``, ``APITimeoutError``, ``APIConnectionError``) as one sentence."""
        status = getattr(error, "status_code", None)
        if status is not None:
            detail = f"{url} answered HTTP {status}: {_server_message(error)}"
            transient = status in _RETRIED_STATUSES or status >= 500
        elif type(error).__name__ == "APITimeoutError":
            detail, transient = f"{url} did not answer within {self.policy.timeout_s:g} s", True
        else:
            detail, transient = f"cannot reach {url}: {error.__cause__ or error}", True
        if transient:
            tries = self.policy.retries + 1
            detail += f" (tried {tries} time{'s' if tries > 1 else ''})"
        return LLMError(redact(detail, (key,)) + _hint_for(status, self.api_key_env))


def _server_message(error: Exception) -> str:
    """The server's own error message if it sent one (both APIs nest it as ``error.message``), else the SDK's text."""
    body = getattr(error, "body", None)
    inner = body.get("error", body) if isinstance(body, dict) else None
    if isinstance(inner, dict) and isinstance(inner.get("message"), str):
        return inner["message"]
    if isinstance(inner, str):
        return inner
    return str(error)


def _hint_for(status: int | None, key_env: str | None) -> str:
    if status in (401, 403):
        where = f"${key_env}" if key_env else "an environment variable (option key_env=NAME)"
        return f"; check the API key in {where}"
    if status == 404:
        return "; check the base URL, which usually ends in /v1, and the model name"
    return ""
