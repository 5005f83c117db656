"""A causal language model run in-process with transformers (the ``llm`` extra).

The model and tokenizer are loaded from a local folder (``save_pretrained``
layout) with no network access. Messages are rendered with the tokenizer's
chat template when it has one, otherwise as a plain "Role: text" transcript
ending in "Assistant:". Temperature 0 decodes greedily, so answers are
reproducible; only the newly generated tokens are returned.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

from lcmsp.llm.base import LLMError

DEFAULT_MAX_NEW_TOKENS = 512


class TransformersClient:
    """A local Hugging Face causal LM (the :class:`~lcmsp.llm.base.LLMClient` protocol)."""

    def __init__(self, folder: str | Path, device: str = "cpu", max_new_tokens: int = DEFAULT_MAX_NEW_TOKENS) -> None:
        path = Path(folder).expanduser()
        if not (path / "config.json").is_file():
            raise ValueError(f"{path} is not a model folder (no config.json); give a folder written by save_pretrained")
        try:
            import torch
            from transformers import AutoModelForCausalLM, AutoTokenizer
        except ImportError as error:
            raise LLMError(f"the transformers client needs the 'llm' extra (pip install 'lcmsp-football[llm]'): {error}") from None
        self._torch = torch
        try:
            self._tokenizer = AutoTokenizer.from_pretrained(path, local_files_only=True)
            self._model = AutoModelForCausalLM.from_pretrained(path, local_files_only=True).to(device)
        except (OSError, ValueError) as error:
            raise LLMError(f"cannot load a causal language model from {path}: {error}") from None
        self._model.eval()
        # The model's identity in cache keys: the absolute folder, so two
        # folders that share a name do not share cached answers.
        self.model = str(path.resolve())
        self.path = path
        self.device = device
        self.max_new_tokens = max_new_tokens

    def __repr__(self) -> str:
        return f"TransformersClient(folder={str(self.path)!r}, device={self.device!r})"

    def chat(
        self,
        messages: Sequence[Mapping[str, str]],
        *,
        temperature: float = 0.0,
        max_tokens: int | None = None,
    ) -> str:
        """Generate the assistant's next turn for ``messages``."""
        torch = self._torch
        input_ids = self._encode(messages)
        limit = getattr(self._model.config, "max_position_embeddings", None) or getattr(
            self._model.config, "n_positions", None
        )
        new_tokens = max_tokens or self.max_new_tokens
        if limit is not None and input_ids.shape[1] + new_tokens > limit:
            raise LLMError(
                f"the prompt has {input_ids.shape[1]} tokens and {new_tokens} more were asked for, "
                f"but {self.model} handles at most {limit}; use a model with a longer context or fewer max tokens"
            )
        pad_id = self._tokenizer.pad_token_id
        if pad_id is None:
            pad_id = self._tokenizer.eos_token_id
        sampling = {"do_sample": True, "temperature": temperature} if temperature > 0 else {"do_sample": False}
        with torch.no_grad():
            output = self._model.generate(
                input_ids.to(self.device),
                attention_mask=torch.ones_like(input_ids).to(self.device),
                max_new_tokens=new_tokens,
                pad_token_id=pad_id,
                **sampling,
            )
        return self._tokenizer.decode(output[0, input_ids.shape[1]:], skip_special_tokens=True)

    def _encode(self, messages: Sequence[Mapping[str, str]]):
        if getattr(self._tokenizer, "chat_template", None):
            text = self._tokenizer.apply_chat_template(
                [dict(m) for m in messages], tokenize=False, add_generation_prompt=True
            )
        else:
            turns = [f"{m['role'].capitalize()}: {m['content']}" for m in messages]
            text = "\n\n".join(turns) + "\n\nAssistant:"
        return self._tokenizer(text, return_tensors="pt")["input_ids"]
