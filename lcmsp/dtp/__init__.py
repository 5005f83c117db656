"""Degree-to-Parameter prompting: LLM translation of instructions into style parameters (paper section 4.3)."""

from lcmsp.dtp.parsing import NoDegreeTableError, ParsedAnswer, parse_answer
from lcmsp.dtp.prompts import PROMPT_VERSION, build_messages, build_prompt, prompt_version
from lcmsp.dtp.translator import DTPConfig, DTPTranslator

__all__ = [
    "DTPConfig",
    "DTPTranslator",
    "NoDegreeTableError",
    "PROMPT_VERSION",
    "ParsedAnswer",
    "build_messages",
    "build_prompt",
    "parse_answer",
    "prompt_version",
]
