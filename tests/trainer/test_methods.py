"""Every CISS method runs one incremental step on a tiny synthetic set and changes what it should."""

import copy

import pytest
import torch
from torch import nn

from topics.config import merge_config
from topics.trainer.config import RunConfig
from topics.trainer.methods import METHODS
from topics.trainer.methods.awt import integrated_gradients
from topics.trainer.methods.base import StepContext
from topics.trainer.run import model_from_checkpoint, resolve_plan, step_dataset, train_run

TINY = {"model": {"width": 8, "aspp_channels": 16, "embed_dim": 8, "aspp_rates": [1, 2, 3]},
        "schedule": {"epochs_base": 1, "epochs_incremental": 1, "batch_size": 4, "crop": [32, 64], "eval_batch_size": 6, "threads": 1}}
HEADS = {"topics": "hyperbolic", "finetune": "euclidean", "joint": "hyperbolic", "mib": "euclidean", "plop": "euclidean",
         "mib-awt": "euclidean", "dkd": "euclidean", "microseg": "euclidean"}


def config_for(method, **extra):
    base = RunConfig(method=method)
    return merge_config(base, {**TINY, "model": {**TINY["model"], "head": HEADS[method]}, **extra})


@pytest.mark.parametrize("method", sorted(METHODS))
def test_each_method_trains_an_incremental_step(method, tiny_synthetic, tmp_path):
    metrics = train_run(config_for(method), tiny_synthetic, tmp_path / method, 0, 1)
    last = metrics["steps"][max(metrics["steps"], key=int)]["val"]
    assert last["miou_all_bg"] is not None and 0 <= last["miou_all_bg"] <= 100
    if not METHODS[method].joint:
        assert "truck" in last["iou"]


def step_one(method, tiny_synthetic, tmp_path, **extra):
    """Base trained, then the step-1 model and context as the trainer builds them."""
    from topics.trainer.run import _build_step_model

    config = config_for(method, **extra)
    train_run(config, tiny_synthetic, tmp_path / "run", 0, 0)
    plan = resolve_plan(config, tiny_synthetic, None)
    model, ctx = _build_step_model(plan, 1, tmp_path / "run", torch.Generator().manual_seed(0))
    return plan, model, ctx


def test_mib_initialisation_keeps_old_predictions_at_the_start_of_the_step(tiny_synthetic, tmp_path):
    plan, model, ctx = step_one("mib", tiny_synthetic, tmp_path)
    image = step_dataset(plan, 1)[0][0][None]
    with torch.no_grad():
        old = torch.softmax(ctx.old_model(image).logits, dim=1)
        new = torch.softmax(model.eval()(image).logits, dim=1)
    torch.testing.assert_close(new[:, 1 : ctx.step.num_old], old[:, 1:], atol=1e-5, rtol=1e-4)
    torch.testing.assert_close(new[:, 0] + new[:, ctx.step.num_old :].sum(1), old[:, 0], atol=1e-5, rtol=1e-4)


def test_dkd_leaves_batch_norm_statistics_untouched(tiny_synthetic, tmp_path):
    config = config_for("dkd")
    train_run(config, tiny_synthetic, tmp_path / "run", 0, 1)
    from topics.trainer.checkpoint import load_checkpoint

    before = load_checkpoint(tmp_path / "run" / "step0.pt")["model"]
    after = load_checkpoint(tmp_path / "run" / "step1.pt")["model"]
    stats = [k for k in before if "running_" in k]
    assert stats and all(torch.equal(before[k], after[k]) for k in stats)
    moved = [k for k in before if k.endswith("conv1.0.weight") and not torch.equal(before[k], after[k])]
    assert moved, "the convolutions still train"


def test_microseg_freezes_the_network_and_old_classifiers(tiny_synthetic, tmp_path):
    train_run(config_for("microseg"), tiny_synthetic, tmp_path / "run", 0, 1)
    from topics.trainer.checkpoint import load_checkpoint

    before = load_checkpoint(tmp_path / "run" / "step0.pt")["model"]
    after = load_checkpoint(tmp_path / "run" / "step1.pt")["model"]
    assert all(torch.equal(before[k], after[k]) for k in before if k.startswith(("backbone", "aspp", "embed")))
    old_rows = before["head.weight"].shape[0]
    # weight decay still shrinks old rows slightly; their gradient is masked
    assert torch.allclose(after["head.weight"][1:old_rows], before["head.weight"][1:old_rows], atol=1e-3)


def test_plop_pseudo_labels_use_per_class_median_entropy(tiny_synthetic, tmp_path):
    plan, model, ctx = step_one("plop", tiny_synthetic, tmp_path)
    method = plan.method
    method.prepare(model, ctx, step_dataset(plan, 1))
    assert method.thresholds.shape == (ctx.step.num_old,)
    assert ((method.thresholds >= 0.001) & (method.thresholds <= 1)).all()


def test_awt_adds_background_weights_on_the_top_attributed_channels(tiny_synthetic, tmp_path):
    plan, model, ctx = step_one("mib-awt", tiny_synthetic, tmp_path)
    before = model.head.weight.detach().clone()
    plan.method.prepare(model, ctx, step_dataset(plan, 1))
    mask = plan.method.selected_channels
    assert mask.sum() == max(1, round(len(mask) * 0.25))
    new = list(ctx.step.new_classes)
    delta = model.head.weight[new] - before[new]
    torch.testing.assert_close(delta, mask * before[0].expand_as(delta))


def test_integrated_gradients_of_a_linear_function_are_input_times_weight():
    w = torch.tensor([1.0, -2.0, 3.0])
    x = torch.tensor([0.5, 1.5, -1.0])
    torch.testing.assert_close(integrated_gradients(lambda v: (v * w).sum(), x, steps=4), x * w)
    quadratic = integrated_gradients(lambda v: (v ** 2).sum(), x, steps=200)
    torch.testing.assert_close(quadratic, x ** 2, rtol=1e-2, atol=1e-2)  # completeness: Σ IG = f(x) − f(0)


@pytest.mark.parametrize("loss", ["tree-min+margin", "hierarchical-bce", "hierarchical-ce", "flat-bce"])
def test_topics_hierarchical_loss_ablations_train(loss, tiny_synthetic, tmp_path):
    config = config_for("topics", method_options={"hierarchical_loss": loss})
    metrics = train_run(config, tiny_synthetic, tmp_path / "run", 0, 1)
    assert metrics["steps"]["1"]["val"]["miou_all_bg"] is not None


def test_joint_trains_as_many_iterations_as_the_whole_incremental_run(tiny_synthetic):
    from topics.trainer.methods.joint import joint_epochs

    assert joint_epochs([100, 12, 12], images=40, batch_size=4) == 13  # 124 iterations at 10 per epoch
    assert joint_epochs([5], images=3, batch_size=8) == 5  # fewer images than a batch: one iteration per epoch
    incremental = resolve_plan(config_for("topics"), tiny_synthetic, None)
    joint = resolve_plan(config_for("joint"), tiny_synthetic, None)
    batch = TINY["schedule"]["batch_size"]
    total = sum(max(1, len(s) // batch) for s in incremental.subsets)  # one epoch per step in TINY
    assert joint.joint_epochs * max(1, len(joint.subsets[0]) // batch) >= total
    assert (joint.joint_epochs - 1) * max(1, len(joint.subsets[0]) // batch) < total


@pytest.mark.parametrize("options", [{"decision": "path-sum", "pseudo_label_rule": "path-sum"},
                                     {"tree_min_ancestors": "top-level", "level_ce_normalisation": "all-pixels"}])
def test_topics_rule_options_train_a_step_and_are_stored_in_the_checkpoint(options, tiny_synthetic, tmp_path):
    from topics.trainer.checkpoint import load_checkpoint

    train_run(config_for("topics", method_options=options), tiny_synthetic, tmp_path / "run", 0, 1)
    stored = load_checkpoint(tmp_path / "run" / "step1.pt")["config"]["method_options"]
    assert {key: stored[key] for key in options} == options


@pytest.mark.parametrize("stride", [1, 4])
def test_loss_stride_subsamples_the_labels_the_losses_see(stride, tiny_synthetic, tmp_path, monkeypatch):
    from topics.trainer.methods.topics import Topics

    seen = []
    original = Topics.loss

    def recording(self, model, out, old_out, labels, ctx):
        seen.append(tuple(labels.shape[-2:]))
        return original(self, model, out, old_out, labels, ctx)

    monkeypatch.setattr(Topics, "loss", recording)
    train_run(config_for("topics", schedule={**TINY["schedule"], "loss_stride": stride}), tiny_synthetic, tmp_path / "run", 0, 0)
    crop = TINY["schedule"]["crop"]
    assert seen and set(seen) == {(crop[0] // stride, crop[1] // stride)}
