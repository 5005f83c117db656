"""The local transformers client on a tiny randomly initialised GPT-2 built here (no download)."""

from __future__ import annotations

from pathlib import Path

import pytest
import tokenizers  # the llm extra's dependencies, installed in CI: a missing one fails here, not skips
import torch
import transformers

from envs.styles import SPECS, get_spec
from lcmsp.dtp.prompts import build_prompt
from lcmsp.dtp.translator import DTPTranslator
from lcmsp.llm.base import LLMError
from lcmsp.llm.local_transformers import TransformersClient
from lcmsp.llm.spec import make_client

MESSAGES = [{"role": "system", "content": "Answer in JSON."}, {"role": "user", "content": "Play on the left wing."}]


@pytest.fixture(scope="module")
def model_folder(tmp_path_factory) -> Path:
    """A 2-layer GPT-2 with a byte-level BPE tokenizer trained on the DTP prompts, saved to a folder."""
    folder = tmp_path_factory.mktemp("tiny-gpt2")
    bpe = tokenizers.Tokenizer(tokenizers.models.BPE())
    bpe.pre_tokenizer = tokenizers.pre_tokenizers.ByteLevel(add_prefix_space=False)
    bpe.decoder = tokenizers.decoders.ByteLevel()
    trainer = tokenizers.trainers.BpeTrainer(
        vocab_size=600, special_tokens=["<|endoftext|>"],
        initial_alphabet=tokenizers.pre_tokenizers.ByteLevel.alphabet(),
    )
    corpus = [build_prompt(get_spec(name), "Play on the left wing.") for name in SPECS]
    bpe.train_from_iterator(corpus, trainer)
    tokenizer = transformers.PreTrainedTokenizerFast(tokenizer_object=bpe, eos_token="<|endoftext|>")
    tokenizer.save_pretrained(folder)
    torch.manual_seed(0)
    config = transformers.GPT2Config(
        vocab_size=len(tokenizer), n_positions=4096, n_embd=32, n_layer=2, n_head=2,
        eos_token_id=tokenizer.eos_token_id, bos_token_id=tokenizer.eos_token_id,
    )
    transformers.GPT2LMHeadModel(config).save_pretrained(folder)
    return folder


@pytest.fixture(scope="module")
def client(model_folder: Path) -> TransformersClient:
    return TransformersClient(model_folder)


def test_loads_and_generates_only_new_text_deterministically(model_folder: Path, client: TransformersClient) -> None:
    assert client.model == str(model_folder.resolve())
    short = client.chat(MESSAGES, max_tokens=4)
    long = client.chat(MESSAGES, max_tokens=24)
    assert isinstance(long, str) and long
    assert client.chat(MESSAGES, max_tokens=24) == long  # greedy at temperature 0
    assert long.startswith(short) and len(long) > len(short)
    assert "Play on the left wing" not in long  # the prompt is not echoed back


def test_spec_builds_the_client_with_its_options(model_folder: Path) -> None:
    client = make_client(f"transformers:{model_folder},max_new_tokens=8,device=cpu")
    assert isinstance(client, TransformersClient) and client.max_new_tokens == 8


def test_random_model_gives_no_table_and_translation_fails_clearly(client: TransformersClient, tmp_path: Path) -> None:
    translator = DTPTranslator.from_options("highway", client=client, cache_dir=tmp_path, max_tokens=16)
    with pytest.raises(LLMError, match="no readable degree table .* even when asked again"):
        translator.translate("highway", "Drive fast in the left lane.")
    assert not any(tmp_path.rglob("*.json"))  # a failure is not cached


def test_prompt_longer_than_the_context_is_a_clear_error(client: TransformersClient) -> None:
    huge = [{"role": "user", "content": "left wing " * 5000}]
    with pytest.raises(LLMError, match="handles at most 4096"):
        client.chat(huge, max_tokens=8)


def test_folder_without_a_model_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not a model folder"):
        TransformersClient(tmp_path)
