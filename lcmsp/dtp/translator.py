"""The DTP translator: instruction -> prompt -> LLM -> degree table -> style (paper section 4.3).

One :meth:`DTPTranslator.translate` call builds the scenario's prompt, asks
the LLM (or the reply cache), reads the degree table out of the answer, and
maps it to style parameters with :func:`lcmsp.translator.degrees_to_style`.
When the answer holds no table, the LLM is asked once more for the table
alone; if that fails too, the translator raises :class:`LLMError`, or returns
the neutral style with a warning when built with ``on_no_table="neutral"``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from envs.styles import get_spec
from lcmsp.dtp.parsing import NoDegreeTableError, ParsedAnswer, parse_answer
from lcmsp.dtp.prompts import build_messages, prompt_version, repair_messages
from lcmsp.llm.base import LLMClient, LLMError
from lcmsp.llm.cache import CacheKey, ReplyCache, default_cache_dir, normalise_instruction
from lcmsp.translator import Translation, degrees_to_style, neutral_degrees, style_to_degrees

_log = logging.getLogger(__name__)

NoTablePolicy = Literal["error", "neutral"]


@dataclass(frozen=True)
class DTPConfig:
    """How the translator talks to its LLM."""

    temperature: float = 0.0
    """Sampling temperature; 0 gives the most repeatable answers."""
    max_tokens: int = 1024
    """Longest answer asked for, reasoning included."""
    repair: bool = True
    """Ask once more for the table alone when an answer has none."""
    on_no_table: NoTablePolicy = "error"
    """What to do when no table comes even after the repair request: raise, or use the neutral style."""

    def __post_init__(self) -> None:
        if self.on_no_table not in ("error", "neutral"):
            raise ValueError(f"on_no_table must be 'error' or 'neutral', got {self.on_no_table!r}")
        if self.max_tokens < 1:
            raise ValueError(f"max_tokens must be at least 1, got {self.max_tokens}")


class DTPTranslator:
    """Translates instructions with an LLM through the Degree-to-Parameter prompt."""

    name = "dtp"

    def __init__(self, client: LLMClient, cache: ReplyCache | None = None, config: DTPConfig = DTPConfig()) -> None:
        self.client = client
        self.cache = cache
        self.config = config
        self.last_from_cache = False
        """Whether the latest :meth:`translate` was answered from the cache (no LLM call)."""

    @classmethod
    def from_options(
        cls,
        scenario: str,
        llm: str | None = None,
        cache_dir: str | Path | None = None,
        cache: bool = True,
        record: str | Path | None = None,
        on_no_table: NoTablePolicy = "error",
        temperature: float = 0.0,
        max_tokens: int = 1024,
        client: LLMClient | None = None,
    ) -> "DTPTranslator":
        """Build from plain options (what :func:`lcmsp.translator.make_translator` passes).

        ``llm`` is an ``--llm`` spec (docs/dtp.md; default ``$LCMSP_LLM``),
        or give a ready ``client``. ``cache_dir`` defaults to
        :func:`~lcmsp.llm.cache.default_cache_dir`; ``cache=False`` turns the
        cache off. ``record`` appends every LLM exchange to a transcript that
        ``replay:PATH`` can answer from later.
        """
        get_spec(scenario)  # an unknown scenario fails here, before any LLM is set up
        if client is None:
            from lcmsp.llm.spec import make_client

            client = make_client(llm)
        if record is not None:
            from lcmsp.llm.replay import RecordingClient

            client = RecordingClient(client, record)
        reply_cache = ReplyCache(cache_dir if cache_dir is not None else default_cache_dir()) if cache else None
        config = DTPConfig(temperature=temperature, max_tokens=max_tokens, on_no_table=on_no_table)
        return cls(client, reply_cache, config)

    def __repr__(self) -> str:
        return f"DTPTranslator(client={self.client!r}, cache={self.cache!r})"

    def translate(self, scenario: str, instruction: str) -> Translation:
        """The style an instruction asks for, with the LLM's reasoning and any warnings."""
        spec = get_spec(scenario)
        instruction = normalise_instruction(instruction)
        if not instruction:
            raise ValueError("the instruction is empty; say what the agent should do")
        key = CacheKey(scenario, prompt_version(spec), self.client.model, instruction)
        replies = self.cache.get(key) if self.cache is not None else None
        self.last_from_cache = replies is not None
        if replies is None:
            parsed, replies = self._ask(scenario, instruction)
            if parsed is not None and self.cache is not None:
                self.cache.put(key, replies)
        else:
            _log.debug("cache hit for %s %r", scenario, instruction)
            parsed = self._parse_replies(scenario, replies)
        warnings: list[str] = []
        if parsed is None:
            if self.config.on_no_table == "error":
                raise LLMError(
                    f"{self.client.model} gave no readable degree table for {instruction!r}, even when asked again. "
                    f"Its answer began {replies[-1].strip()[:160]!r}"
                )
            warnings.append("the LLM gave no readable degree table; using the neutral style")
            parsed = ParsedAnswer(neutral_degrees(spec), "\n\n".join(replies).strip())
        style, mapping_warnings = degrees_to_style(spec, parsed.degrees)
        return Translation(
            scenario=scenario,
            instruction=instruction,
            style=style,
            degrees=style_to_degrees(spec, style),
            translator=self.name,
            reasoning=parsed.reasoning,
            warnings=warnings + parsed.warnings + mapping_warnings,
        )

    def _ask(self, scenario: str, instruction: str) -> tuple[ParsedAnswer | None, list[str]]:
        spec = get_spec(scenario)
        messages = build_messages(spec, instruction)
        replies = [self._chat(messages)]
        try:
            return parse_answer(spec, replies[0]), replies
        except NoDegreeTableError as error:
            if not self.config.repair:
                return None, replies
            _log.info("asking %s again for the table: %s", self.client.model, error)
        replies.append(self._chat(repair_messages(spec, messages, replies[0])))
        return self._parse_replies(scenario, replies), replies

    def _parse_replies(self, scenario: str, replies: list[str]) -> ParsedAnswer | None:
        """The table from the last reply; the first reply's reasoning is kept when a repair was needed."""
        spec = get_spec(scenario)
        try:
            parsed = parse_answer(spec, replies[-1])
        except NoDegreeTableError:
            return None
        if len(replies) > 1:
            parsed.reasoning = "\n\n".join(part for part in (replies[0].strip(), parsed.reasoning) if part)
            parsed.warnings.insert(0, "the first answer had no readable table; it came after one repair request")
        return parsed

    def _chat(self, messages: list[dict[str, str]]) -> str:
        return self.client.chat(messages, temperature=self.config.temperature, max_tokens=self.config.max_tokens)
