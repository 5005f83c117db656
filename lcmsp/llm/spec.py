"""The ``--llm SPEC`` syntax: one string names an LLM client and its settings.

::

    KIND:TARGET[@BASE_URL][,OPTION=VALUE]...

========================  =====================================================
``openai:MODEL``          OpenAI (key from ``$OPENAI_API_KEY``, required)
``openai:MODEL@URL``      any OpenAI-compatible server at URL (key optional)
``ollama:MODEL``          Ollama, default ``http://127.0.0.1:11434/v1``
``vllm:MODEL``            vLLM, default ``http://127.0.0.1:8000/v1``
``llamacpp:MODEL``        llama.cpp ``llama-server``, default ``http://127.0.0.1:8080/v1``
``lmstudio:MODEL``        LM Studio, default ``http://127.0.0.1:1234/v1``
``anthropic:MODEL[@URL]`` Anthropic messages API (key from ``$ANTHROPIC_API_KEY``)
``transformers:FOLDER``   a local causal LM folder, run in-process
``replay:FILE.jsonl``     answers from a recorded transcript
========================  =====================================================

Options: ``key_env=NAME`` (the environment variable holding the API key; the
local servers send none unless this is given), ``timeout=SECONDS`` per request,
``retries=N`` further tries after a transient failure (the SDK's back-off:
0.5 s doubling up to 8 s, or the server's ``Retry-After``), and for
``transformers`` ``device=cpu|cuda`` and ``max_new_tokens=N``. An ``@`` is read as the start of a base URL only when
``http://`` or ``https://`` follows, so model names such as
``claude-x@20240620`` or ``llama3:8b`` pass through unchanged.

Without ``--llm`` the spec comes from ``$LCMSP_LLM``. A spec never holds a key.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from lcmsp.llm.base import LLMClient

LLM_ENV = "LCMSP_LLM"

# OpenAI-compatible local servers: kind -> default base URL.
_LOCAL_SERVERS: dict[str, str] = {
    "ollama": "http://127.0.0.1:11434/v1",
    "vllm": "http://127.0.0.1:8000/v1",
    "llamacpp": "http://127.0.0.1:8080/v1",
    "lmstudio": "http://127.0.0.1:1234/v1",
}
_HTTP_KINDS = ("openai", "anthropic", *_LOCAL_SERVERS)
_KINDS = (*_HTTP_KINDS, "transformers", "replay")
_HTTP_OPTIONS = ("key_env", "timeout", "retries")
# Options that existed once, with what to do instead.
_RETIRED_OPTIONS = {"backoff": "the SDK's own back-off applies (0.5 s doubling up to 8 s, or the server's "
                               "Retry-After); remove backoff=..."}
_OPTIONS: dict[str, tuple[str, ...]] = {
    **{kind: _HTTP_OPTIONS for kind in _HTTP_KINDS},
    "transformers": ("device", "max_new_tokens"),
    "replay": (),
}
_ALL_OPTIONS = tuple(sorted({name for names in _OPTIONS.values() for name in names}))

EXAMPLES = (
    "openai:gpt-4o",
    "vllm:Qwen/Qwen2.5-7B-Instruct",
    "openai:my-model@http://127.0.0.1:8000/v1",
    "anthropic:claude-sonnet-4-5",
    "transformers:/models/my-causal-lm",
    "replay:runs/transcript.jsonl",
)


@dataclass(frozen=True)
class LLMSpec:
    """A parsed ``--llm`` string."""

    kind: str
    target: str
    """The model name, or the folder / transcript path."""
    base_url: str | None = None
    options: dict[str, str] = field(default_factory=dict)

    def __str__(self) -> str:
        text = f"{self.kind}:{self.target}"
        if self.base_url:
            text += f"@{self.base_url}"
        return text + "".join(f",{name}={value}" for name, value in self.options.items())


def _syntax_error(text: str, problem: str) -> ValueError:
    return ValueError(
        f"--llm {text!r}: {problem}. Write KIND:MODEL[@BASE_URL][,OPTION=VALUE]..., "
        f"e.g. {' or '.join(EXAMPLES[:3])} (kinds: {', '.join(_KINDS)}); see docs/dtp.md"
    )


def parse_llm_spec(text: str) -> LLMSpec:
    """Parse a spec string, or raise ``ValueError`` saying what is wrong and what to write."""
    text = text.strip()
    kind, sep, rest = text.partition(":")
    kind = kind.strip().lower()
    if not sep or kind not in _KINDS:
        raise _syntax_error(text, f"unknown kind {kind!r}" if sep else "no KIND: prefix")
    options: dict[str, str] = {}
    # Options are trailing ",name=value" pieces with a known name, so that a
    # comma inside a path or URL is not mistaken for one.
    while "," in rest:
        head, _, last = rest.rpartition(",")
        name, eq, value = last.partition("=")
        if eq and name.strip() in _RETIRED_OPTIONS:
            raise _syntax_error(text, f"option {name.strip()!r} is gone: {_RETIRED_OPTIONS[name.strip()]}")
        if not eq or name.strip() not in _ALL_OPTIONS:
            break
        if name.strip() not in _OPTIONS[kind]:
            raise _syntax_error(text, f"option {name.strip()!r} does not apply to {kind}; it takes {', '.join(_OPTIONS[kind]) or 'none'}")
        options[name.strip()] = value.strip()
        rest = head
    options = dict(reversed(options.items()))
    base_url = None
    if kind in _HTTP_KINDS:
        for scheme in ("@http://", "@https://"):
            at = rest.rfind(scheme)
            if at >= 0:
                rest, base_url = rest[:at], rest[at + 1:]
                break
    rest = rest.strip()
    if not rest:
        what = "a folder" if kind == "transformers" else "a transcript file" if kind == "replay" else "a model name"
        raise _syntax_error(text, f"{kind} needs {what} after the colon")
    return LLMSpec(kind, rest, base_url, options)


def resolve_spec(text: str | None) -> LLMSpec:
    """``text`` if given, else ``$LCMSP_LLM``; a clear error when neither is set."""
    if text is None or not text.strip():
        text = os.environ.get(LLM_ENV, "")
        if not text.strip():
            raise ValueError(f"no LLM chosen: pass --llm SPEC or set {LLM_ENV} (e.g. {LLM_ENV}={EXAMPLES[0]})")
    return parse_llm_spec(text)


def _number(spec: LLMSpec, name: str, kind: type, default):
    if name not in spec.options:
        return default
    try:
        value = kind(spec.options[name])
    except ValueError:
        raise ValueError(f"--llm option {name}={spec.options[name]!r} must be a {kind.__name__}") from None
    if value < 0:
        raise ValueError(f"--llm option {name}={value} must not be negative")
    return value


def make_client(spec: LLMSpec | str | None) -> LLMClient:
    """Build the client a spec names (a string is parsed first; None reads ``$LCMSP_LLM``)."""
    if not isinstance(spec, LLMSpec):
        spec = resolve_spec(spec)
    if spec.kind == "replay":
        from lcmsp.llm.replay import ReplayClient

        return ReplayClient(spec.target)
    if spec.kind == "transformers":
        from lcmsp.llm.local_transformers import DEFAULT_MAX_NEW_TOKENS, TransformersClient

        return TransformersClient(
            spec.target,
            device=spec.options.get("device", "cpu"),
            max_new_tokens=_number(spec, "max_new_tokens", int, DEFAULT_MAX_NEW_TOKENS),
        )

    from lcmsp.llm.sdk import RequestPolicy

    defaults = RequestPolicy()
    policy = RequestPolicy(timeout_s=_number(spec, "timeout", float, defaults.timeout_s),
                           retries=_number(spec, "retries", int, defaults.retries))
    if spec.kind == "anthropic":
        from lcmsp.llm.anthropic import ANTHROPIC_BASE_URL, ANTHROPIC_KEY_ENV, AnthropicClient

        return AnthropicClient(
            spec.target, spec.base_url or ANTHROPIC_BASE_URL, spec.options.get("key_env", ANTHROPIC_KEY_ENV), policy
        )

    from lcmsp.llm.openai_compat import OPENAI_BASE_URL, OPENAI_KEY_ENV, OpenAICompatClient

    if spec.kind == "openai":
        base_url = spec.base_url or OPENAI_BASE_URL
        key_env = spec.options.get("key_env", OPENAI_KEY_ENV)
        return OpenAICompatClient(spec.target, base_url, key_env, policy, require_key=base_url == OPENAI_BASE_URL)
    return OpenAICompatClient(
        spec.target, spec.base_url or _LOCAL_SERVERS[spec.kind], spec.options.get("key_env"), policy
    )
