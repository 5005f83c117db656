"""Retries with exponential back-off for LLM calls.

A call is retried only when it failed in a way that may pass on its own (a
time-out, a refused connection, HTTP 429 or 5xx): such failures raise
:class:`TransientLLMError`. Anything else (a wrong model name, a missing key)
fails at once, since asking again would only waste the user's time.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Callable, TypeVar

from lcmsp.llm.base import LLMError

_log = logging.getLogger(__name__)

T = TypeVar("T")


class TransientLLMError(LLMError):
    """A failure worth retrying; ``retry_after_s`` is the server's hint, if it gave one."""

    def __init__(self, message: str, retry_after_s: float | None = None) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


@dataclass(frozen=True)
class RetryPolicy:
    """How long one request may take and how often it is tried."""

    timeout_s: float = 60.0
    """Time-out of one HTTP request (connect and read), in seconds."""
    attempts: int = 3
    """Tries in all, the first included; 1 means no retry."""
    backoff_s: float = 1.0
    """Wait before the first retry; doubled before each further one."""
    max_backoff_s: float = 30.0
    """Cap on one wait, the server's Retry-After hint included."""

    def __post_init__(self) -> None:
        if self.timeout_s <= 0:
            raise ValueError(f"timeout must be positive seconds, got {self.timeout_s}")
        if self.attempts < 1:
            raise ValueError(f"retries: attempts must be at least 1, got {self.attempts}")
        if self.backoff_s < 0 or self.max_backoff_s < 0:
            raise ValueError("back-off times must not be negative")

    def delay_s(self, retry: int, hint_s: float | None = None) -> float:
        """The wait before retry number ``retry`` (1-based)."""
        delay = self.backoff_s * 2 ** (retry - 1)
        if hint_s is not None:
            delay = max(delay, hint_s)
        return min(delay, self.max_backoff_s)


def call_with_retries(
    call: Callable[[], T],
    policy: RetryPolicy,
    *,
    what: str,
    sleep: Callable[[float], None] = time.sleep,
) -> T:
    """Run ``call``, retrying on :class:`TransientLLMError` as ``policy`` allows.

    The final error names ``what`` was being done and how many tries were made.
    """
    for attempt in range(1, policy.attempts + 1):
        try:
            return call()
        except TransientLLMError as error:
            if attempt == policy.attempts:
                tries = "try" if policy.attempts == 1 else "tries"
                raise LLMError(f"{what} failed after {policy.attempts} {tries}: {error}") from error
            delay = policy.delay_s(attempt, error.retry_after_s)
            _log.warning("%s: %s; retry %d of %d in %.1f s", what, error, attempt, policy.attempts - 1, delay)
            sleep(delay)
    raise AssertionError("unreachable")  # the loop returns or raises
