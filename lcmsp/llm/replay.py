"""Recorded LLM transcripts: write them while running, answer from them later.

A transcript is a JSONL file, one exchange a line:
``{"model": ..., "messages": [...], "reply": ..., "temperature": ..., "max_tokens": ...}``.
:class:`RecordingClient` appends one line per call of the client it wraps;
:class:`ReplayClient` answers a request with the reply recorded for exactly the
same messages, so an experiment can be reproduced without the LLM, bit for
bit. A request that was never recorded is an error, not a guess.
"""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Mapping, Sequence

from lcmsp.llm.base import LLMClient, LLMError


def _request_key(messages: Sequence[Mapping[str, str]]) -> str:
    return json.dumps([[m["role"], m["content"]] for m in messages], ensure_ascii=False)


class ReplayClient:
    """Answers from a transcript file (the :class:`~lcmsp.llm.base.LLMClient` protocol).

    When the same request was recorded several times, the replies are given
    in recorded order and the last one is repeated after that.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path).expanduser()
        if not self.path.is_file():
            raise ValueError(f"transcript {self.path} does not exist; record one with --record PATH")
        self._replies: dict[str, list[str]] = {}
        models: list[str] = []
        for number, line in enumerate(self.path.read_text(encoding="utf-8").splitlines(), start=1):
            if not line.strip():
                continue
            try:
                entry = json.loads(line)
                key, reply = _request_key(entry["messages"]), entry["reply"]
            except (json.JSONDecodeError, KeyError, TypeError):
                raise ValueError(
                    f"{self.path} line {number} is not a transcript entry "
                    '({"model", "messages", "reply"} as JSON)'
                ) from None
            self._replies.setdefault(key, []).append(reply)
            if entry.get("model") and entry["model"] not in models:
                models.append(entry["model"])
        if not self._replies:
            raise ValueError(f"transcript {self.path} has no entries")
        # The cache key uses the model name: replaying a recording keeps the
        # recorded model's name, so cached and replayed answers agree.
        self.model = models[0] if len(models) == 1 else f"replay:{self.path.name}"
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return f"ReplayClient(path={str(self.path)!r})"

    def chat(
        self,
        messages: Sequence[Mapping[str, str]],
        *,
        temperature: float = 0.0,
        max_tokens: int | None = None,
    ) -> str:
        """The recorded reply to exactly these messages."""
        with self._lock:
            replies = self._replies.get(_request_key(messages))
            if not replies:
                last = messages[-1]["content"] if messages else ""
                raise LLMError(
                    f"transcript {self.path} has no reply recorded for this request "
                    f"(last message starts {last[:80]!r}); the prompt or instruction differs from the recording"
                )
            return replies.pop(0) if len(replies) > 1 else replies[0]


class RecordingClient:
    """Wraps a client and appends every exchange to a transcript file."""

    def __init__(self, inner: LLMClient, path: str | Path) -> None:
        self.inner = inner
        self.model = inner.model
        self.path = Path(path).expanduser()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return f"RecordingClient({self.inner!r}, path={str(self.path)!r})"

    def chat(
        self,
        messages: Sequence[Mapping[str, str]],
        *,
        temperature: float = 0.0,
        max_tokens: int | None = None,
    ) -> str:
        reply = self.inner.chat(messages, temperature=temperature, max_tokens=max_tokens)
        entry = {
            "model": self.model,
            "messages": [{"role": m["role"], "content": m["content"]} for m in messages],
            "reply": reply,
            "temperature": temperature,
            "max_tokens": max_tokens,
        }
        with self._lock, self.path.open("a", encoding="utf-8") as stream:
            stream.write(json.dumps(entry, ensure_ascii=False) + "\n")
        return reply
