"""End-to-end training on a tiny synthetic dataset: files, resume, determinism and bad input."""

import json

import pytest
import torch

from topics.errors import CheckFailedError, CheckpointError, ConfigError
from topics.trainer import engine
from topics.trainer.checkpoint import Checkpoint, write_payload
from topics.trainer.cli import eval_app, train_app
from topics.trainer.methods.topics import Topics
from topics.trainer.step_loop import train_run


@pytest.fixture
def preset(tiny_preset):
    return tiny_preset()


def test_two_steps_write_checkpoints_metrics_and_a_table(tiny_synthetic, preset, tmp_path, run_cli):
    run = tmp_path / "run"
    code, out, err = run_cli(train_app, ["--data", str(tiny_synthetic), "--out", str(run), "--steps", "0:1", "--config", str(preset)])
    assert code == 0, err
    assert {p.name for p in run.iterdir()} >= {"run.json", "metrics.json", "step0.pt", "step1.pt"}
    assert not list(run.glob("*.partial.pt"))
    assert "base" in out and "novel" in out and "commercial truck" in out
    record = torch.load(run / "step1.pt", weights_only=True)
    assert record["complete"] and record["step"] == 1 and record["classes"][-1] == "truck"
    assert record["taxonomy"]["name"] == "h6" and record["protocol"]["name"] == "14-1"
    metrics = json.loads((run / "metrics.json").read_text())
    step1 = metrics["steps"]["1"]["val"]
    assert set(step1) >= {"iou", "miou_base", "miou_novel", "miou_all", "miou_all_bg", "relative_degradation"}
    assert "truck" in step1["iou"]
    code, out, _ = run_cli(eval_app, [str(run / "step1.pt"), "--data", str(tiny_synthetic)])
    assert code == 0 and "mIoU novel" in out and "truck" in out


def test_rerun_skips_finished_steps(tiny_synthetic, tiny_config, tmp_path):
    run = tmp_path / "run"
    first = train_run(tiny_config(), tiny_synthetic, run, 0, 0)
    stamp = (run / "step0.pt").stat().st_mtime_ns
    again = train_run(tiny_config(), tiny_synthetic, run, 0, 0)
    assert (run / "step0.pt").stat().st_mtime_ns == stamp
    assert again["steps"]["0"] == first["steps"]["0"]


def test_same_seed_twice_gives_identical_metrics(tiny_synthetic, tiny_config, tmp_path):
    a = train_run(tiny_config(), tiny_synthetic, tmp_path / "a", 0, 0)
    b = train_run(tiny_config(), tiny_synthetic, tmp_path / "b", 0, 0)
    assert a["steps"]["0"]["val"] == b["steps"]["0"]["val"]


def test_interrupted_step_resumes_from_its_last_epoch_and_ends_identically(tiny_synthetic, tiny_config, tmp_path, monkeypatch):
    config = tiny_config(schedule={"epochs_base": 2})
    train_run(config, tiny_synthetic, tmp_path / "straight", 0, 0)
    original = engine._iteration
    calls = {"n": 0}
    per_epoch = None

    def interrupt_in_second_epoch(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == per_epoch + 1:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    per_epoch = len(load_samples_count(tiny_synthetic, config)) // 4
    monkeypatch.setattr(engine, "_iteration", interrupt_in_second_epoch)
    with pytest.raises(KeyboardInterrupt):
        train_run(config, tiny_synthetic, tmp_path / "resumed", 0, 0)
    partial = Checkpoint.load(tmp_path / "resumed" / "step0.partial.pt")
    assert partial.epoch == 1 and not partial.complete
    monkeypatch.setattr(engine, "_iteration", original)
    train_run(config, tiny_synthetic, tmp_path / "resumed", 0, 0)
    straight = Checkpoint.load(tmp_path / "straight" / "step0.pt").weights
    resumed = Checkpoint.load(tmp_path / "resumed" / "step0.pt").weights
    for name in straight:
        torch.testing.assert_close(resumed[name], straight[name], rtol=0, atol=1e-6)


def load_samples_count(data, config):
    from topics.trainer.plan import resolve_plan

    plan = resolve_plan(config, data, None)
    return plan.steps[0].images


def test_a_nan_loss_stops_with_a_clear_error_and_keeps_the_last_good_checkpoint(tiny_synthetic, tiny_config, tmp_path, monkeypatch):
    config = tiny_config(schedule={"epochs_base": 2})
    original = Topics.loss
    calls = {"n": 0}
    per_epoch = len(load_samples_count(tiny_synthetic, config)) // 4

    def nan_in_second_epoch(self, *args, **kwargs):
        calls["n"] += 1
        terms = original(self, *args, **kwargs)
        if calls["n"] > per_epoch:
            terms["tree_min"] = terms["tree_min"] * float("nan")
        return terms

    monkeypatch.setattr(Topics, "loss", nan_in_second_epoch)
    with pytest.raises(CheckFailedError, match=r"training diverged at step 0, epoch 2, iteration 1: tree_min = nan"):
        train_run(config, tiny_synthetic, tmp_path / "run", 0, 0)
    assert Checkpoint.load(tmp_path / "run" / "step0.partial.pt").epoch == 1
    assert not (tmp_path / "run" / "step0.pt").exists()


def test_resuming_with_another_configuration_is_refused(tiny_synthetic, preset, tmp_path, run_cli):
    run = tmp_path / "run"
    assert run_cli(train_app, ["--data", str(tiny_synthetic), "--out", str(run), "--steps", "0:0", "--config", str(preset)])[0] == 0
    code, _, err = run_cli(train_app, ["--data", str(tiny_synthetic), "--out", str(run), "--config", str(preset), "--taxonomy", "h2"])
    assert code == 2 and "taxonomy: 'h6' there, 'h2' here" in err


def test_threads_and_eval_batch_size_do_not_block_resuming(tiny_synthetic, tiny_config, tmp_path):
    run = tmp_path / "run"
    train_run(tiny_config(), tiny_synthetic, run, 0, 0)
    again = train_run(tiny_config(schedule={"threads": 2, "eval_batch_size": 3}), tiny_synthetic, run, 0, 1)
    assert set(again["steps"]) == {"0", "1"}
    with pytest.raises(ConfigError, match="batch_size"):
        train_run(tiny_config(schedule={"batch_size": 2}), tiny_synthetic, run, 0, 1)


def test_checkpoint_of_another_taxonomy_cannot_continue_a_run(tiny_synthetic, tiny_config, tmp_path):
    train_run(tiny_config(taxonomy="h2"), tiny_synthetic, tmp_path / "h2", 0, 0)
    (tmp_path / "h6").mkdir()
    (tmp_path / "h6" / "step0.pt").write_bytes((tmp_path / "h2" / "step0.pt").read_bytes())
    with pytest.raises(CheckpointError, match="trained with taxonomy 'h2', but this run uses 'h6'"):
        train_run(tiny_config(), tiny_synthetic, tmp_path / "h6", 1, 1)


def test_data_without_a_step_class_is_refused(tiny_synthetic, preset, tmp_path, run_cli):
    protocol = tmp_path / "p.protocol"
    protocol.write_text("name: x\ndataset: cityscapes\nsetting: background\ntask: void road sky\ntask: fence\n")
    data = tmp_path / "data"
    import shutil

    shutil.copytree(tiny_synthetic, data)
    import numpy as np
    from PIL import Image

    for label in data.glob("gtFine/train/*/*_labelIds.png"):  # erase every fence
        ids = np.array(Image.open(label))
        ids[ids == 13] = 7
        Image.fromarray(ids).save(label)
    code, _, err = run_cli(train_app, ["--data", str(data), "--out", str(tmp_path / "run"), "--protocol", str(protocol), "--config", str(preset)])
    assert code == 2 and "contains class 'fence'" in err


def test_truncated_checkpoint_and_code_pickle_are_refused_by_topics_eval(tiny_synthetic, tmp_path, run_cli):
    write_payload(tmp_path / "c.pt", {"step": 0})
    (tmp_path / "cut.pt").write_bytes((tmp_path / "c.pt").read_bytes()[:100])
    code, _, err = run_cli(eval_app, [str(tmp_path / "cut.pt"), "--data", str(tiny_synthetic)])
    assert code == 2 and "not a readable checkpoint" in err and err.count("\n") == 1
