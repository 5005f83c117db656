"""TALAR as a translator: the same interface as DTP, offline and without an LLM.

``make_translator("talar", scenario=...)`` builds a :class:`TalarTranslator`
from the model shipped in ``baselines/talar/models/<scenario>.pt`` and the
packaged MiniLM encoder, with the model's fine-tuned adapters merged into it;
``model_path`` and ``encoder_path`` name others.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from baselines.talar.adapter import LoraSettings
from baselines.talar.encoder import EncoderConfig, SentenceEncoder, check_instruction
from baselines.talar.model import TalarModel, load_model
from envs.styles import get_spec
from lcmsp.translator import Translation, degrees_to_style

MODELS_DIR = Path(__file__).resolve().parent / "models"


def default_model_path(scenario: str) -> Path:
    """Where the shipped heads of a scenario lie."""
    get_spec(scenario)  # raises for an unknown scenario
    return MODELS_DIR / f"{scenario}.pt"


def check_encoder(model: TalarModel, encoder: SentenceEncoder) -> None:
    """Refuse an encoder other than the one the heads were trained on, or one adapted already."""
    trained, given = model.encoder, encoder.identity
    if model.finetuned != encoder.adapted:
        state = "fine-tuned" if model.finetuned else "frozen-encoder"
        raise ValueError(
            f"the TALAR model for {model.scenario} is a {state} model, but the encoder given "
            f"{'has' if encoder.adapted else 'has no'} adapters; build it with TalarTranslator.from_options"
        )
    if trained.get("pooling", "pooler") != given["pooling"]:
        raise ValueError(
            f"the TALAR heads for {model.scenario} were trained on {trained.get('pooling')!r} pooling, "
            f"the encoder given uses {given['pooling']!r}"
        )
    depth = trained.get("layers", encoder.full_depth)  # models saved before the option ran every block
    if depth != given["layers"]:
        raise ValueError(
            f"the TALAR heads for {model.scenario} were trained on the first {depth} encoder blocks, the encoder "
            f"given runs {given['layers']}; build it with EncoderConfig(layers={depth})"
        )
    if trained.get("fingerprint") != given["fingerprint"] or trained.get("hidden_size") != given["hidden_size"]:
        raise ValueError(
            f"the TALAR heads for {model.scenario} were trained on encoder {trained.get('name')!r} "
            f"(fingerprint {trained.get('fingerprint')}), but {given['name']!r} (fingerprint {given['fingerprint']}) "
            "was given; use that encoder or retrain with scripts/train_talar.py --encoder-path"
        )


class TalarTranslator:
    """Instruction -> encoder (fine-tuned or frozen) -> trained heads -> degree table -> style."""

    name = "talar"

    def __init__(self, model: TalarModel, encoder: SentenceEncoder) -> None:
        check_encoder(model, encoder)
        self.model = model
        self.encoder = encoder
        self.spec = get_spec(model.scenario)

    @classmethod
    def from_options(
        cls,
        scenario: str,
        model_path: str | None = None,
        encoder_path: str | None = None,
        max_tokens: int | None = None,
        **unknown: object,
    ) -> "TalarTranslator":
        """Build from CLI-style options: the shipped model and encoder unless paths are given."""
        if unknown:
            raise ValueError(
                f"unknown TALAR option(s) {', '.join(sorted(unknown))}; known: model_path, encoder_path, max_tokens"
            )
        path = Path(model_path) if model_path else default_model_path(scenario)
        if not model_path and not path.is_file():
            raise ValueError(
                f"no TALAR model is shipped for {scenario!r} (TALAR covers the low-level scenarios "
                "highway, grf-single-player and grf-two-player); give model_path"
            )
        model = load_model(path)
        if model.scenario != scenario:
            raise ValueError(f"{path} holds a TALAR model for {model.scenario!r}, not {scenario!r}")
        layers = model.encoder.get("layers")
        config = EncoderConfig(path=encoder_path, pooling=str(model.encoder.get("pooling", "pooler")),
                               layers=None if layers is None else int(layers))
        config.max_tokens = int(max_tokens or model.meta.get("max_tokens", config.max_tokens))
        encoder = SentenceEncoder(config)
        if model.adapter is not None:
            encoder.load_adapter(LoraSettings.from_json(model.adapter["settings"]), model.adapter["state"])
        return cls(model, encoder)

    def translate(self, scenario: str, instruction: str) -> Translation:
        """Classify one instruction into a degree table and its style."""
        return self.translate_many(scenario, [instruction])[0]

    def translate_many(self, scenario: str, instructions: Sequence[str]) -> list[Translation]:
        """Classify a batch of instructions (one encoder pass per batch)."""
        if scenario != self.model.scenario:
            raise ValueError(f"this TALAR translator was trained for {self.model.scenario!r}, not {scenario!r}")
        texts = [check_instruction(text, self.encoder.config.max_chars) for text in instructions]
        pooled, truncated = self.encoder.encode_checked(texts)
        classes, confidence = self.model.heads.predict(pooled)
        heads = self.model.heads.heads
        results = []
        for text, row, probs, cut in zip(texts, classes, confidence, truncated):
            degrees = {head.key: head.degrees[int(c)] for head, c in zip(heads, row)}
            style, warnings = degrees_to_style(self.spec, degrees)
            if cut:
                warnings.append(
                    f"instruction longer than {self.encoder.config.max_tokens} word pieces: only its start was read"
                )
            reasoning = "; ".join(
                f"{head.key}: {head.labels[int(c)]} (p={float(p):.2f})" for head, c, p in zip(heads, row, probs)
            )
            results.append(Translation(scenario, text, style, degrees, self.name, reasoning, warnings))
        return results
