"""TALAR: the encoder offline, heads from the spec, frozen and fine-tuned training, the model file, the translator."""

from __future__ import annotations

import dataclasses
import socket

import numpy as np
import pytest
import torch

from baselines.talar.adapter import LoraSettings
from baselines.talar.encoder import EncoderConfig, SentenceEncoder
from baselines.talar.model import build_heads, load_model
from baselines.talar.train import (
    EmbeddingCache, FinetuneConfig, TrainConfig, head_labels, majority_classes, score, train_talar,
)
from baselines.talar.translator import TalarTranslator, default_model_path
from envs.styles import get_spec
from envs.scenarios import get_scenario
from lcmsp.instructions import UNSEEN, low_level_scenarios, load_instructions, split
from lcmsp.translator import degree_keys, make_translator


@pytest.fixture(scope="module")
def encoder():
    """The packaged MiniLM, loaded with every network connection refused."""
    def refuse(*args, **kwargs):
        raise OSError("network disabled in this test")

    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("HF_HUB_OFFLINE", "1")
        patch.setattr(socket.socket, "connect", refuse)
        patch.setattr(socket, "create_connection", refuse)
        loaded = SentenceEncoder()
        vectors = loaded.encode(["Drive fast in the left lane.", "Park the bus."])
    yield loaded, vectors


@pytest.fixture(scope="module")
def highway_run(encoder):
    enc, _ = encoder
    cache = EmbeddingCache(enc)
    return train_talar("highway", TrainConfig(finetune=None), cache=cache), cache


def test_encoder_loads_offline_and_is_frozen(encoder):
    enc, vectors = encoder
    assert vectors.shape == (2, 384) and vectors.dtype == np.float32
    assert not np.allclose(vectors[0], vectors[1])
    assert not any(p.requires_grad for p in enc.model.parameters())
    # Alone or padded in a batch, a text gets the same vector up to float rounding.
    np.testing.assert_allclose(enc.encode(["Drive fast in the left lane."])[0], vectors[0], atol=1e-5)
    assert enc.identity["hidden_size"] == 384 and len(enc.identity["fingerprint"]) == 16


def test_encoder_rejects_a_folder_that_is_not_a_model(tmp_path):
    with pytest.raises(ValueError, match="not a model folder"):
        SentenceEncoder(EncoderConfig(path=str(tmp_path)))
    with pytest.raises(ValueError, match="unknown pooling"):
        SentenceEncoder(EncoderConfig(pooling="max"))


@pytest.mark.parametrize("scenario", low_level_scenarios() + ("grf-5v5",))
def test_heads_come_from_the_spec(scenario):
    spec = get_spec(scenario)
    heads = build_heads(spec)
    assert [h.key for h in heads] == degree_keys(spec)
    for head in heads:
        if head.key in {p.name for p in spec.float_params}:
            assert head.degrees == (0, 5, 10)
        else:
            group = next(g for g in spec.groups if g.name == head.key)
            assert head.degrees == (-1, *range(len(group.options)))
            assert head.labels[1:] == group.option_labels


def test_training_beats_chance_on_held_out_instructions(highway_run):
    result, _ = highway_run
    held_out = [r for r in result.split.test if r.type != UNSEEN]
    assert held_out and not {r.id for r in held_out} & {r.id for r in result.split.train}
    # Chance for an exact match over four heads (3 x 3 x 3 x 4 classes) is 1/108; a constant
    # guess of each head's commonest class never matches a labelled target.
    assert result.majority_test.accuracy() == 0.0
    exact = np.mean([result.test.correct.get(k, 0) / result.test.total[k] for k in ("normal", "short")])
    assert exact >= 0.25
    majority_per_head = np.mean(list(result.majority_test.per_head.values()))
    assert np.mean(list(result.test.per_head.values())) >= majority_per_head + 0.1


def test_save_and_load_give_identical_outputs(highway_run, encoder, tmp_path):
    result, cache = highway_run
    path = tmp_path / "highway.pt"
    result.model.save(path)
    loaded = load_model(path)
    assert path.stat().st_size < 300_000
    x = torch.as_tensor(cache.embed([r.text for r in result.split.test]))
    for before, after in zip(result.model.heads(x), loaded.heads(x)):
        assert torch.equal(before, after)
    enc, _ = encoder
    texts = [r.text for r in result.split.test[:10]]
    first = TalarTranslator(result.model, enc).translate_many("highway", texts)
    second = TalarTranslator(loaded, enc).translate_many("highway", texts)
    assert [t.degrees for t in first] == [t.degrees for t in second]
    assert all(np.array_equal(a.style, b.style) for a, b in zip(first, second))
    assert loaded.meta["split_seed"] == 0 and loaded.encoder == enc.identity


def test_load_refuses_a_mismatched_spec_encoder_or_file(highway_run, encoder, tmp_path):
    result, _ = highway_run
    path = tmp_path / "highway.pt"
    result.model.save(path)
    newer = dataclasses.replace(get_spec("highway"), version=2)
    with pytest.raises(ValueError, match=r"style spec v1 .* installed spec is v2.*Retrain"):
        load_model(path, spec=newer)
    with pytest.raises(ValueError, match="not 'grf-single-player'"):
        load_model(path, spec=get_spec("grf-single-player"))
    stranger = dataclasses.replace(result.model, encoder={**result.model.encoder, "fingerprint": "0" * 16})
    with pytest.raises(ValueError, match="trained on encoder"):
        TalarTranslator(stranger, encoder[0])
    junk = tmp_path / "junk.pt"
    torch.save({"weights": torch.zeros(3)}, junk)
    with pytest.raises(ValueError, match="not a TALAR model file"):
        load_model(junk)
    (tmp_path / "text.pt").write_text("hello")
    with pytest.raises(ValueError, match="not a TALAR model file"):
        load_model(tmp_path / "text.pt")


def test_bad_input_gets_a_clear_error_or_a_reported_truncation(highway_run, encoder):
    translator = TalarTranslator(highway_run[0].model, encoder[0])
    for blank in ("", "   \n"):
        with pytest.raises(ValueError, match="instruction is empty"):
            translator.translate("highway", blank)
    for not_text in (None, 42, ["drive fast"]):
        with pytest.raises(TypeError, match="must be a str"):
            translator.translate("highway", not_text)
    with pytest.raises(ValueError, match="at most 2000 are accepted"):
        translator.translate("highway", "drive fast " * 500)
    with pytest.raises(ValueError, match="trained for 'highway'"):
        translator.translate("grf-5v5", "drive fast")
    long_text = "Drive fast in the left lane. " + "The weather is lovely and the road is quiet today. " * 30
    result = translator.translate("highway", long_text)
    assert any("only its start was read" in w for w in result.warnings)
    short = translator.translate("highway", "Drive fast in the left lane.")
    assert not any("only its start" in w for w in short.warnings)
    assert set(short.degrees) == set(degree_keys(get_spec("highway")))
    get_spec("highway").validate(short.style)


@pytest.mark.parametrize("scenario", low_level_scenarios())
def test_shipped_model_translates_offline_above_chance(scenario):
    assert default_model_path(scenario).stat().st_size < 5_000_000  # adapters and heads, not an encoder copy
    translator = make_translator("talar", scenario=scenario)
    model = translator.model
    assert model.finetuned and translator.encoder.adapted
    records = load_instructions(scenario)
    parts = split(records, model.meta["train_fraction"], model.meta["val_fraction"], model.meta["split_seed"])
    translations = translator.translate_many(scenario, [r.text for r in parts.test])
    assert all(t.translator == "talar" and t.scenario == scenario for t in translations)
    exact = np.mean([np.array_equal(t.style, r.style()) for t, r in zip(translations, parts.test)])
    train_y = head_labels(model.heads, parts.train)
    majority = score(model.heads, majority_classes(train_y, len(parts.test)), parts.test).accuracy()
    assert exact >= majority + 0.1
    assert exact == pytest.approx(model.meta["test_alignment"]["total"], abs=1e-3)  # the file's report is true


def test_make_translator_reports_bad_options():
    with pytest.raises(ValueError, match="unknown TALAR option"):
        make_translator("talar", scenario="highway", temperature=0.3)
    with pytest.raises(ValueError, match="no TALAR model is shipped for 'grf-5v5'"):
        make_translator("talar", scenario="grf-5v5")


@pytest.fixture(scope="module")
def tiny_finetune(encoder):
    """A seconds-long fine-tuning run: set-1 of highway, two epochs averaged, adapters on the top block only."""
    enc, _ = encoder
    records = [r for r in load_instructions("highway") if r.set == "set-1" and r.type != UNSEEN]
    lora = LoraSettings(rank=4, layers=(5,))
    config = TrainConfig(finetune=FinetuneConfig(lora=lora, max_epochs=2, patience=2, average_from=1))
    return train_talar("highway", config, records=records, cache=EmbeddingCache(enc)), records


def test_weight_average_must_start_within_the_epochs():
    with pytest.raises(ValueError, match=r"average_from is 5: give an epoch from 1 to max_epochs \(3\)"):
        FinetuneConfig(max_epochs=3, average_from=5)
    assert FinetuneConfig(max_epochs=3, average_from=None).average_from is None  # best single epoch instead


def test_finetuning_trains_adapters_only_and_leaves_the_packaged_encoder_alone(tiny_finetune, encoder):
    result, _ = tiny_finetune
    enc, vectors = encoder
    state = result.model.adapter["state"]
    assert state and all("lora_" in name and ".layer.5." in name for name in state)
    # rank 4 on query, key, value and the three dense layers of one block: 4 * (384 + 384) each, but
    # intermediate (384 -> 1536) and output (1536 -> 384) have 4 * (384 + 1536).
    assert sum(t.numel() for t in state.values()) == 4 * 4 * 768 + 2 * 4 * 1920
    assert any(float(t.abs().sum()) > 0 for name, t in state.items() if "lora_B" in name)  # B starts at 0: it trained
    assert result.model.encoder == enc.identity  # the identity of the packaged encoder it started from
    np.testing.assert_allclose(enc.encode(["Drive fast in the left lane."])[0], vectors[0], atol=1e-5)
    tuned = result.encoder.encode(["Drive fast in the left lane."])[0]
    assert not np.allclose(tuned, vectors[0], atol=1e-3)


def test_finetuned_model_file_loads_over_the_packaged_encoder(tiny_finetune, tmp_path):
    result, records = tiny_finetune
    path = tmp_path / "highway.pt"
    result.model.save(path)
    assert path.stat().st_size < 500_000
    loaded = load_model(path)
    assert loaded.finetuned and loaded.meta["finetuned"] is True
    translator = TalarTranslator.from_options("highway", model_path=str(path))
    texts = [r.text for r in records[:40]]
    # The file's adapters, merged into a fresh packaged encoder, reproduce the trained encoder.
    np.testing.assert_allclose(translator.encoder.encode(texts), result.encoder.encode(texts), atol=1e-4)
    trained = TalarTranslator(result.model, result.encoder).translate_many("highway", texts)
    assert [t.degrees for t in translator.translate_many("highway", texts)] == [t.degrees for t in trained]
    with pytest.raises(ValueError, match="fine-tuned model, but the encoder given has no adapters"):
        TalarTranslator(loaded, SentenceEncoder(EncoderConfig(pooling=result.model.encoder["pooling"])))


@pytest.mark.parametrize("scenario", low_level_scenarios())
def test_shipped_model_translates_the_demo_defaults_to_their_labels(scenario):
    translator = make_translator("talar", scenario=scenario)
    records = {r.id: r for r in load_instructions(scenario)}
    for record_id in get_scenario(scenario).demo.instructions:
        record = records[record_id]
        translation = translator.translate(scenario, record.text)
        assert np.array_equal(translation.style, record.style()), (record.text, translation.reasoning)


def test_a_truncated_encoder_runs_the_lower_blocks_and_its_model_reloads_at_that_depth(encoder, tmp_path):
    enc, _ = encoder
    text = "Drive fast in the left lane."
    shallow = SentenceEncoder(EncoderConfig(pooling="mean", layers=2))
    assert shallow.depth == 2 and shallow.full_depth == 6 and shallow.identity["layers"] == 2
    # Its output is the mean of the full encoder's hidden states entering block 2.
    states = SentenceEncoder(EncoderConfig(pooling="mean")).hidden_below([text], 2)[0]
    np.testing.assert_allclose(shallow.encode([text])[0], states.mean(dim=0).numpy(), atol=1e-5)

    records = [r for r in load_instructions("highway") if r.set == "set-1" and r.type != UNSEEN]
    tune = FinetuneConfig(lora=LoraSettings(rank=4, layers=(1,)), max_epochs=1, average_from=1)
    result = train_talar("highway", TrainConfig(encoder=shallow.config, finetune=tune), records=records,
                         cache=EmbeddingCache(shallow))
    assert all(".layer.1." in name for name in result.model.adapter["state"])
    path = tmp_path / "highway.pt"
    result.model.save(path)
    translator = TalarTranslator.from_options("highway", model_path=str(path))
    assert translator.encoder.depth == 2
    texts = [r.text for r in records[:20]]
    np.testing.assert_allclose(translator.encoder.encode(texts), result.encoder.encode(texts), atol=1e-4)
    full = SentenceEncoder(EncoderConfig(pooling="mean"))
    full.adapted = True  # a full-depth encoder with adapters: only its depth is wrong
    with pytest.raises(ValueError, match=r"trained on the first 2 encoder blocks, the encoder given runs 6"):
        TalarTranslator(load_model(path), full)
    assert enc.identity["layers"] == 6  # EncoderConfig runs every block unless told otherwise


def test_encoder_depth_and_adapted_blocks_must_exist():
    with pytest.raises(ValueError, match=r"encoder layers is 7: give a number of blocks from 1 to 6"):
        SentenceEncoder(EncoderConfig(layers=7))
    with pytest.raises(ValueError, match=r"encoder layers is 0"):
        SentenceEncoder(EncoderConfig(layers=0))
    records = [r for r in load_instructions("highway") if r.set == "set-1" and r.type != UNSEEN][:30]
    config = TrainConfig(encoder=EncoderConfig(pooling="mean", layers=3),
                         finetune=FinetuneConfig(lora=LoraSettings(layers=(2, 3)), max_epochs=1, average_from=1))
    with pytest.raises(ValueError, match=r"LoRA layers \[3\] are not blocks of this encoder, which runs blocks 0-2"):
        train_talar("highway", config, records=records)
