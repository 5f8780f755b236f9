import json

from topics.cli import run_app
from topics.trainer.cli import train_app


def dry_run(argv, capsys):
    code = run_app(train_app, ["--data", "d", "--out", "o", "--dry-run", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_explicit_options_override_the_preset_which_overrides_defaults(tmp_path, capsys):
    preset = tmp_path / "p.toml"
    preset.write_text("seed = 5\n[schedule]\nepochs_base = 3\nbatch_size = 4\n[optim]\nlr_base = 0.02\n")
    code, out, err = dry_run(["--config", str(preset), "--epochs-base", "7", "--seed", "9"], capsys)
    assert code == 0, err
    config = json.loads(out)
    assert config["schedule"]["epochs_base"] == 7 and config["seed"] == 9  # explicit wins
    assert config["schedule"]["batch_size"] == 4 and config["optim"]["lr_base"] == 0.02  # preset wins over defaults
    assert config["schedule"]["epochs_incremental"] == 20  # default
    assert config["method_options"]["relation_weight"] == 10.0


def test_method_default_head_applies_unless_chosen(capsys):
    assert json.loads(dry_run(["--method", "finetune"], capsys)[1])["model"]["head"] == "euclidean"
    assert json.loads(dry_run(["--method", "finetune", "--head", "hyperbolic"], capsys)[1])["model"]["head"] == "hyperbolic"
    assert json.loads(dry_run([], capsys)[1])["model"]["head"] == "hyperbolic"


def test_unknown_preset_keys_and_bad_values_are_one_line_errors(tmp_path, capsys):
    preset = tmp_path / "p.toml"
    preset.write_text("[schedule]\nepochz = 3\n")
    code, _, err = dry_run(["--config", str(preset)], capsys)
    assert code == 2 and "unknown setting 'epochz'" in err and err.count("\n") == 1
    code, _, err = dry_run(["--curvature", "-1"], capsys)
    assert code == 2 and "model.curvature = -1.0 is out of range" in err
    code, _, err = dry_run(["--steps", "two"], capsys)
    assert code == 2 and "--steps must look like A:B" in err
    code, _, err = dry_run(["--method", "magic"], capsys)
    assert code == 2 and "'magic' is not one of 'topics', 'finetune'" in err and err.count("\n") == 1
    code, _, err = dry_run(["--head", "spherical"], capsys)
    assert code == 2 and "'spherical' is not one of 'hyperbolic', 'euclidean'" in err
    preset.write_text('method = "magic"\n')
    code, _, err = dry_run(["--config", str(preset)], capsys)
    assert code == 2 and "unknown method 'magic'" in err
    preset.write_text("[schedule\n")
    code, _, err = dry_run(["--config", str(preset)], capsys)
    assert code == 2 and "not valid TOML" in err
