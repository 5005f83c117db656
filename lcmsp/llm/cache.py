"""A file cache of LLM replies, so a repeated instruction makes no LLM call.

An entry is keyed by the scenario, the prompt version, the model name and the
instruction (whitespace collapsed) and holds the raw replies of the exchange
(the first answer and, when one was needed, the answer to the repair
request). Replies rather than parsed tables are kept so that an improved
parser applies to cached answers too.

One JSON file per entry, named by the SHA-256 of the key and written
atomically; nothing secret is ever part of a key or an entry.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

CACHE_DIR_ENV = "LCMSP_CACHE_DIR"


def default_cache_dir() -> Path:
    """``$LCMSP_CACHE_DIR``, else ``$XDG_CACHE_HOME/lcmsp/llm``, else ``~/.cache/lcmsp/llm``."""
    if os.environ.get(CACHE_DIR_ENV):
        return Path(os.environ[CACHE_DIR_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "lcmsp" / "llm"


def normalise_instruction(instruction: str) -> str:
    """The instruction as the cache sees it: surrounding and repeated whitespace removed."""
    return " ".join(instruction.split())


@dataclass(frozen=True)
class CacheKey:
    """What makes two requests the same."""

    scenario: str
    prompt_version: str
    model: str
    instruction: str

    def digest(self) -> str:
        canonical = json.dumps(asdict(self), sort_keys=True, ensure_ascii=False)
        return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


class ReplyCache:
    """Replies on disk under ``directory``."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory).expanduser()

    def __repr__(self) -> str:
        return f"ReplyCache({str(self.directory)!r})"

    def _path(self, key: CacheKey) -> Path:
        digest = key.digest()
        return self.directory / digest[:2] / f"{digest}.json"

    def get(self, key: CacheKey) -> list[str] | None:
        """The cached replies for ``key``, or None. A damaged entry counts as absent."""
        path = self._path(key)
        try:
            entry = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            return None
        replies = entry.get("replies") if isinstance(entry, dict) else None
        if entry.get("key") != asdict(key) or not isinstance(replies, list) or not replies:
            return None  # a hash collision or a damaged file
        return [str(r) for r in replies]

    def put(self, key: CacheKey, replies: list[str]) -> Path:
        """Store ``replies`` for ``key`` (atomically) and return the file written."""
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        entry = {"key": asdict(key), "replies": list(replies), "created_unix_s": round(time.time(), 3)}
        handle, temp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
        try:
            with os.fdopen(handle, "w", encoding="utf-8") as stream:
                json.dump(entry, stream, ensure_ascii=False, indent=1)
            os.replace(temp, path)
        except BaseException:
            Path(temp).unlink(missing_ok=True)
            raise
        return path
