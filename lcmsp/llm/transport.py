"""HTTP for the LLM clients: POST JSON with the standard library, keeping secrets out of errors.

Both HTTP clients (OpenAI-compatible and Anthropic) send their requests
through :func:`post_json`. Header values are never logged, and any secret the
caller names is blanked out of every error text, because some servers echo
the key they were given in their error body.
"""

from __future__ import annotations

import http.client
import json
import logging
import os
import socket
import urllib.error
import urllib.request
from typing import Iterable, Mapping

from lcmsp.llm.base import LLMError
from lcmsp.llm.retry import RetryPolicy, TransientLLMError, call_with_retries

_log = logging.getLogger(__name__)

_REDACTED = "[redacted]"
_BODY_EXCERPT_CHARS = 300


def redact(text: str, secrets: Iterable[str | None]) -> str:
    """``text`` with every non-empty secret replaced by a marker."""
    for secret in secrets:
        if secret:
            text = text.replace(secret, _REDACTED)
    return text


def post_json(
    url: str,
    body: Mapping,
    headers: Mapping[str, str],
    *,
    timeout_s: float,
    secrets: Iterable[str | None] = (),
    key_env: str | None = None,
) -> dict:
    """POST ``body`` as JSON and return the decoded JSON answer.

    Raises :class:`TransientLLMError` for failures that may pass (time-out,
    connection refused, 408/409/429/5xx) and :class:`LLMError` otherwise.
    ``key_env`` names the variable the key came from, for the hint on a 401.
    """
    secrets = tuple(secrets)
    data = json.dumps(body).encode("utf-8")
    request = urllib.request.Request(url, data=data, method="POST")
    request.add_header("Content-Type", "application/json")
    for name, value in headers.items():
        request.add_header(name, value)
    _log.debug("POST %s (%d bytes)", url, len(data))
    try:
        with urllib.request.urlopen(request, timeout=timeout_s) as response:
            raw = response.read()
    except urllib.error.HTTPError as error:
        detail = redact(_error_detail(error), secrets)
        message = f"{url} answered HTTP {error.code}: {detail}"
        if error.code in (408, 409, 429) or error.code >= 500:
            raise TransientLLMError(message, _retry_after_s(error)) from None
        raise LLMError(message + _hint_for(error.code, key_env)) from None
    except (TimeoutError, socket.timeout):
        raise TransientLLMError(f"{url} did not answer within {timeout_s:g} s") from None
    except urllib.error.URLError as error:
        reason = error.reason
        if isinstance(reason, (TimeoutError, socket.timeout)):
            raise TransientLLMError(f"{url} did not answer within {timeout_s:g} s") from None
        raise TransientLLMError(f"cannot reach {url}: {redact(str(reason), secrets)}") from None
    except (ConnectionError, http.client.HTTPException) as error:
        raise TransientLLMError(f"connection to {url} broke: {redact(str(error), secrets)}") from None
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        excerpt = redact(raw[:_BODY_EXCERPT_CHARS].decode("utf-8", "replace"), secrets)
        raise LLMError(f"{url} answered with something that is not JSON: {excerpt!r}") from None


def _error_detail(error: urllib.error.HTTPError) -> str:
    """The server's own error message if it sent one, else a short excerpt of the body."""
    try:
        raw = error.read()[:4096].decode("utf-8", "replace")
    except Exception:  # a broken body must not hide the status code
        return error.reason or "no details"
    try:
        payload = json.loads(raw)
    except json.JSONDecodeError:
        return raw[:_BODY_EXCERPT_CHARS].strip() or str(error.reason)
    if isinstance(payload, dict):
        inner = payload.get("error", payload)
        if isinstance(inner, dict) and isinstance(inner.get("message"), str):
            return inner["message"]
        if isinstance(inner, str):
            return inner
    return raw[:_BODY_EXCERPT_CHARS]


def _retry_after_s(error: urllib.error.HTTPError) -> float | None:
    value = error.headers.get("Retry-After") if error.headers else None
    try:
        return float(value) if value is not None else None
    except ValueError:  # an HTTP date: fall back to our own back-off
        return None


def _hint_for(status: int, key_env: str | None) -> str:
    if status in (401, 403):
        where = f"${key_env}" if key_env else "an environment variable (option key_env=NAME)"
        return f" (check the API key in {where})"
    if status == 404:
        return " (check the base URL, which usually ends in /v1, and the model name)"
    return ""


class HTTPChatClient:
    """What the HTTP clients share: endpoint checks, a key-free ``repr``, and POST with retries."""

    def __init__(self, model: str, base_url: str, api_key_env: str | None, retry: RetryPolicy) -> None:
        if not model:
            raise ValueError(f"{type(self).__name__} needs a model name (the part after KIND: in --llm)")
        if not base_url.startswith(("http://", "https://")):
            raise ValueError(f"base URL {base_url!r} must start with http:// or https://")
        self.model = model
        self.base_url = base_url.rstrip("/")
        self.api_key_env = api_key_env
        self.retry = retry

    def __repr__(self) -> str:
        return f"{type(self).__name__}(model={self.model!r}, base_url={self.base_url!r}, api_key_env={self.api_key_env!r})"

    def _api_key(self) -> str | None:
        """The key, read now from the environment and never stored."""
        return os.environ.get(self.api_key_env) if self.api_key_env else None

    def _post(self, url: str, body: Mapping, headers: Mapping[str, str], key: str | None, what: str) -> dict:
        return call_with_retries(
            lambda: post_json(url, body, headers, timeout_s=self.retry.timeout_s, secrets=(key,), key_env=self.api_key_env),
            self.retry,
            what=what,
        )
