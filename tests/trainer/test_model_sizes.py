"""``--model-size``: named architecture presets, stored in the run like every other setting."""

import json

from topics.trainer.choices import ModelSize
from topics.trainer.config import MODEL_SIZES
from topics.trainer.model import SegmentationNet
from topics.trainer.run_config import build_run_config
from topics.trainer.step_loop import train_run


def dry_run(run_cli, argv):
    from topics.trainer.cli import train_app

    return run_cli(train_app, ["--data", "d", "--out", "o", "--dry-run", *argv])


def test_a_size_sets_its_architecture_and_is_recorded(run_cli):
    code, out, err = dry_run(run_cli, ["--model-size", "small"])
    assert code == 0, err
    model = json.loads(out)["model"]
    assert model["size"] == "small" and model["output_stride"] == 16
    assert {k: model[k] for k in MODEL_SIZES[ModelSize.SMALL]} == MODEL_SIZES[ModelSize.SMALL]
    assert json.loads(dry_run(run_cli, [])[1])["model"]["size"] == "base"


def test_explicit_architecture_settings_override_the_size(tmp_path, run_cli):
    preset = tmp_path / "p.toml"
    preset.write_text("[model]\nwidth = 12\n")
    code, out, err = dry_run(run_cli, ["--model-size", "large", "--config", str(preset)])
    assert code == 0, err
    model = json.loads(out)["model"]
    assert model["width"] == 12 and model["aspp_channels"] == MODEL_SIZES[ModelSize.LARGE]["aspp_channels"]


def test_an_unknown_size_is_a_one_line_error(tmp_path, run_cli):
    code, _, err = dry_run(run_cli, ["--model-size", "huge"])
    assert code == 2 and "'huge' is not one of 'small', 'base', 'large'" in err and err.count("\n") == 1
    preset = tmp_path / "p.toml"
    preset.write_text('[model]\nsize = "huge"\n')
    code, _, err = dry_run(run_cli, ["--config", str(preset)])
    assert code == 2 and "model.size: 'huge' is not one of: small, base, large" in err


def test_sizes_order_cost():
    sizes = [SegmentationNet(build_run_config({"model": {"size": s.value}}).model, 20) for s in ModelSize]
    parameters = [sum(p.numel() for p in m.parameters()) for m in sizes]
    assert parameters == sorted(parameters) and len(set(parameters)) == 3


def test_runs_from_before_the_setting_resume_as_base(tiny_synthetic, tiny_config, tmp_path):
    run = tmp_path / "run"
    train_run(tiny_config(), tiny_synthetic, run, 0, 0)
    record = json.loads((run / "run.json").read_text())
    del record["model"]["size"]
    (run / "run.json").write_text(json.dumps(record))
    assert train_run(tiny_config(), tiny_synthetic, run, 0, 0)["steps"]["0"]
