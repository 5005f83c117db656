"""The protocol every LLM client follows."""

from __future__ import annotations

from typing import Mapping, Protocol, Sequence


class LLMError(RuntimeError):
    """An LLM could not be reached or gave no usable answer; the message says why."""


class LLMClient(Protocol):
    """A chat model: a list of ``{"role": ..., "content": ...}`` messages in, text out."""

    model: str

    def chat(
        self,
        messages: Sequence[Mapping[str, str]],
        *,
        temperature: float = 0.0,
        max_tokens: int | None = None,
    ) -> str: ...
