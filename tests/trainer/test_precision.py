"""Training precision: bf16 autocast for the body only, float32 everywhere else, auto by CPU."""

import json

import pytest
import torch

from topics.errors import ConfigError
from topics.trainer import engine, precision
from topics.trainer.checkpoint import Checkpoint
from topics.trainer.model import SegmentationNet
from topics.trainer.precision import Precision, autocast, resolve_precision
from topics.trainer.run_config import RunConfig
from topics.trainer.step_loop import train_run


@pytest.mark.parametrize("head", ["hyperbolic", "euclidean"])
def test_under_bf16_the_body_runs_in_bf16_and_the_head_in_float32(head, tiny_config):
    model = SegmentationNet(tiny_config(model={"head": head}).model, 5)
    with autocast(Precision.BF16):
        out = model(torch.randn(2, 3, 32, 64))
    assert out.features[0].dtype == torch.bfloat16, "the backbone computes in bf16"
    assert out.embedding.dtype == torch.float32 and out.logits.dtype == torch.float32
    with autocast(Precision.FP32):
        assert model(torch.randn(2, 3, 32, 64)).features[0].dtype == torch.float32


def test_a_bf16_step_trains_with_float32_weights_and_checkpoint(tiny_synthetic, tiny_config, tmp_path, monkeypatch):
    seen = []
    original = engine._iteration

    def spy(model, wrapped, method, ctx, data, indices, optimizer, settings):
        before = {name: p.detach().clone() for name, p in model.named_parameters()}
        terms = original(model, wrapped, method, ctx, data, indices, optimizer, settings)
        seen.append((settings.precision, before, {name: p.detach() for name, p in model.named_parameters()}))
        return terms

    monkeypatch.setattr(engine, "_iteration", spy)
    run = tmp_path / "run"
    train_run(tiny_config(schedule={"precision": "bf16"}), tiny_synthetic, run, 0, 0)
    settings, before, after = seen[0]
    assert settings is Precision.BF16
    assert all(p.dtype == torch.float32 for p in after.values()), "weights stay float32"
    assert not torch.equal(before["backbone.stem.0.0.weight"], after["backbone.stem.0.0.weight"]), "the body learns"
    assert not torch.equal(before["head.offsets"], after["head.offsets"]), "the head learns"
    checkpoint = Checkpoint.load(run / "step0.pt")
    assert checkpoint.config.schedule.precision is Precision.BF16
    assert all(t.dtype in (torch.float32, torch.int64) for t in checkpoint.weights.values())


def test_auto_takes_bf16_only_where_the_cpu_has_bf16_units(monkeypatch):
    monkeypatch.setattr(precision, "cpu_bf16_units", lambda: ["AMX-BF16"])
    assert resolve_precision(Precision.AUTO)[0] is Precision.BF16
    monkeypatch.setattr(precision, "cpu_bf16_units", lambda: [])
    chosen, why = resolve_precision(Precision.AUTO)
    assert chosen is Precision.FP32 and "no AMX-BF16" in why
    assert resolve_precision(Precision.BF16)[0] is Precision.BF16, "an explicit choice is kept"


def test_a_run_on_a_cpu_without_bf16_trains_in_fp32_and_records_it(tiny_synthetic, tiny_config, tmp_path, monkeypatch, caplog):
    monkeypatch.setattr(precision, "cpu_bf16_units", lambda: [])
    run = tmp_path / "run"
    with caplog.at_level("INFO"):
        train_run(tiny_config(), tiny_synthetic, run, 0, 0)
    assert "training precision: fp32 (auto: this CPU has no AMX-BF16 or AVX512-BF16)" in caplog.text
    assert json.loads((run / "run.json").read_text())["schedule"]["precision"] == "fp32"
    # the same run on a bf16 machine resolves auto differently: the result would differ, so it is refused
    monkeypatch.setattr(precision, "cpu_bf16_units", lambda: ["AVX512-BF16"])
    with pytest.raises(ConfigError, match="precision"):
        train_run(tiny_config(), tiny_synthetic, run, 0, 0)
    train_run(tiny_config(schedule={"precision": "fp32"}), tiny_synthetic, run, 0, 0)  # naming it resumes


def resume_a_run_recorded_without(section: str, key: str, tiny_synthetic, tiny_config, run) -> None:
    """Train a run, drop ``section.key`` from its record (a run from before that setting), resume it."""
    train_run(tiny_config(schedule={"precision": "fp32"}), tiny_synthetic, run, 0, 0)
    record = json.loads((run / "run.json").read_text())
    del record[section][key]
    (run / "run.json").write_text(json.dumps(record))
    train_run(tiny_config(schedule={"precision": "fp32"}), tiny_synthetic, run, 0, 0)


def test_runs_from_before_the_setting_resume_as_fp32(tiny_synthetic, tiny_config, tmp_path):
    resume_a_run_recorded_without("schedule", "precision", tiny_synthetic, tiny_config, tmp_path / "run")


def test_runs_from_before_a_method_option_resume_under_its_default(tiny_synthetic, tiny_config, tmp_path):
    run = tmp_path / "run"
    resume_a_run_recorded_without("method_options", "imprint_rest_quantile", tiny_synthetic, tiny_config, run)
    with pytest.raises(ConfigError, match="imprint_rest_quantile: 0.0 there, 0.5 here"):  # a real difference still stops it
        train_run(tiny_config(schedule={"precision": "fp32"}, method_options={"imprint_rest_quantile": 0.5}), tiny_synthetic, run, 0, 0)


def test_an_unknown_precision_is_a_config_error():
    with pytest.raises(ConfigError, match="bf16"):
        RunConfig.from_dict({"schedule": {"precision": "fp16"}})
