"""Every CISS method runs one incremental step on a tiny synthetic set and changes what it should."""


import numpy as np
import pytest
import torch

from topics.trainer.methods import METHODS
from topics.trainer.methods.awt import integrated_gradients
from topics.trainer.plan import resolve_plan
from topics.trainer.step_loop import step_dataset, train_run

HEADS = {"topics": "hyperbolic", "finetune": "euclidean", "joint": "hyperbolic", "mib": "euclidean", "plop": "euclidean",
         "mib-awt": "euclidean", "dkd": "euclidean", "microseg": "euclidean"}


@pytest.fixture
def config_for(tiny_config):
    """config_for(method, **sections) -> the conftest's tiny configuration for ``method`` and its head."""

    def make(method, **extra):
        return tiny_config(method=method, model={"head": HEADS[method]}, **extra)

    return make


@pytest.fixture
def topics_terms(monkeypatch):
    """{incremental step?: {term: had a non-zero gradient on some batch}}: the loss terms TOPICS
    hands the trainer at the base and at incremental steps, and whether each reaches the weights."""
    from topics.trainer.methods.topics import Topics

    seen: dict[bool, dict[str, bool]] = {}
    original = Topics.loss

    def recording(self, model, out, old_out, labels, ctx):
        terms = original(self, model, out, old_out, labels, ctx)
        step = seen.setdefault(old_out is not None, {})
        weights = [p for p in model.parameters() if p.requires_grad]
        for name, value in terms.items():
            if not step.get(name):  # until it is seen active
                grads = torch.autograd.grad(value, weights, retain_graph=True, allow_unused=True) if value.requires_grad else []
                step[name] = any(g is not None and bool(g.abs().sum() > 0) for g in grads)
        return terms

    monkeypatch.setattr(Topics, "loss", recording)
    return seen


@pytest.mark.parametrize("method", sorted(METHODS))
def test_each_method_trains_an_incremental_step(method, config_for, tiny_synthetic, tmp_path):
    metrics = train_run(config_for(method), tiny_synthetic, tmp_path / method, 0, 1)
    last = metrics["steps"][max(metrics["steps"], key=int)]["val"]
    assert last["miou_all_bg"] is not None and 0 <= last["miou_all_bg"] <= 100
    if method != "joint":  # joint trains the last step's classes only
        assert "truck" in last["iou"]


def step_one(config_for, method, tiny_synthetic, tmp_path, **extra):
    """Base trained, then the step-1 model and context as the trainer builds them."""
    from topics.trainer.step_loop import _build_step_model

    config = config_for(method, **extra)
    train_run(config, tiny_synthetic, tmp_path / "run", 0, 0)
    plan = resolve_plan(config, tiny_synthetic, None)
    model, ctx = _build_step_model(plan, 1, tmp_path / "run", torch.Generator().manual_seed(0))
    return plan, model, ctx


def test_mib_initialisation_keeps_old_predictions_at_the_start_of_the_step(config_for, tiny_synthetic, tmp_path):
    plan, model, ctx = step_one(config_for, "mib", tiny_synthetic, tmp_path)
    image = step_dataset(plan, 1)[0][0][None]
    with torch.no_grad():
        old = torch.softmax(ctx.old_model(image).logits, dim=1)
        new = torch.softmax(model.eval()(image).logits, dim=1)
    torch.testing.assert_close(new[:, 1 : ctx.step.num_old], old[:, 1:], atol=1e-5, rtol=1e-4)
    torch.testing.assert_close(new[:, 0] + new[:, ctx.step.num_old :].sum(1), old[:, 0], atol=1e-5, rtol=1e-4)


def test_dkd_leaves_batch_norm_statistics_untouched(config_for, tiny_synthetic, tmp_path):
    config = config_for("dkd")
    train_run(config, tiny_synthetic, tmp_path / "run", 0, 1)
    from topics.trainer.checkpoint import Checkpoint

    before = Checkpoint.load(tmp_path / "run" / "step0.pt").weights
    after = Checkpoint.load(tmp_path / "run" / "step1.pt").weights
    stats = [k for k in before if "running_" in k]
    assert stats and all(torch.equal(before[k], after[k]) for k in stats)
    moved = [k for k in before if k.endswith("conv1.0.weight") and not torch.equal(before[k], after[k])]
    assert moved, "the convolutions still train"


def test_microseg_freezes_the_network_and_old_classifiers(config_for, tiny_synthetic, tmp_path):
    train_run(config_for("microseg"), tiny_synthetic, tmp_path / "run", 0, 1)
    from topics.trainer.checkpoint import Checkpoint

    before = Checkpoint.load(tmp_path / "run" / "step0.pt").weights
    after = Checkpoint.load(tmp_path / "run" / "step1.pt").weights
    assert all(torch.equal(before[k], after[k]) for k in before if k.startswith(("backbone", "aspp", "embed")))
    old_rows = before["head.weight"].shape[0]
    # weight decay still shrinks old rows slightly; their gradient is masked
    assert torch.allclose(after["head.weight"][1:old_rows], before["head.weight"][1:old_rows], atol=1e-3)


def test_plop_thresholds_are_the_per_class_median_entropy_of_background_pixels(config_for, tiny_synthetic, tmp_path):
    plan, model, ctx = step_one(config_for, "plop", tiny_synthetic, tmp_path)
    method = plan.method
    data = step_dataset(plan, 1)
    samples = [data[i] for i in range(len(data))]  # fewer than median_images (128): every image is used
    method.prepare(model, ctx, samples)
    # oracle: per old class, the median over background pixels that the old model assigns to it of
    # H(softmax(z)) / log C, in float64; floored at 0.001, 1 for a class no such pixel is assigned to
    values = [[] for _ in range(ctx.step.num_old)]
    with torch.no_grad():
        for image, label in samples:
            z = ctx.old_model(image[None]).full_logits(label.shape)[0].double()
            p = torch.softmax(z, dim=0)
            entropy = -(p * torch.log(p)).sum(dim=0) / np.log(z.shape[0])
            predicted = z.argmax(dim=0)
            for c in range(ctx.step.num_old):
                values[c] += entropy[(label == 0) & (predicted == c)].tolist()
    expected = torch.tensor([max(float(np.median(v)), 0.001) if v else 1.0 for v in values], dtype=torch.float64)
    assert sum(1 for v in values if v) >= 2, "the check needs classes the old model assigns background pixels to"
    torch.testing.assert_close(method.thresholds.double(), expected, rtol=1e-5, atol=1e-5)


def test_awt_adds_background_weights_on_the_top_attributed_channels(config_for, tiny_synthetic, tmp_path):
    plan, model, ctx = step_one(config_for, "mib-awt", tiny_synthetic, tmp_path)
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


DISTILLATION = {"relation", "radius"}  # L_rel and L_dist: incremental steps only, whatever L_hier is
# At an incremental step, L_dist needs old-class (pseudo-)labelled pixels and the margin needs two
# classes of one parent; the step's own labels hold one new class, and after one tiny base epoch no
# pixel passes the default pseudo-label threshold (0.5), so both are 0 there. They are checked
# active at a lower threshold (test_topics_old_class_terms_are_active_on_pseudo_labelled_old_classes).
NEED_OLD_CLASS_PIXELS = {"radius", "margin"}
ABLATION_TERMS = {  # the terms that replace (or extend) L_hier = tree_min + level_ce
    "tree-min+margin": {"tree_min", "level_ce", "margin"},
    "hierarchical-bce": {"path_bce"},
    "hierarchical-ce": {"path_ce"},
    "flat-bce": {"flat_bce"},
}


@pytest.mark.parametrize("loss", sorted(ABLATION_TERMS))
def test_topics_hierarchical_loss_ablations_train_on_their_own_terms(loss, config_for, topics_terms, tiny_synthetic, tmp_path):
    config = config_for("topics", method_options={"hierarchical_loss": loss})
    metrics = train_run(config, tiny_synthetic, tmp_path / "run", 0, 1)
    assert metrics["steps"]["1"]["val"]["miou_all_bg"] is not None
    own = ABLATION_TERMS[loss]
    # exactly these terms are trained; each one has a gradient on the weights (but see NEED_OLD_CLASS_PIXELS)
    assert topics_terms[False] == dict.fromkeys(own, True)
    assert set(topics_terms[True]) == own | DISTILLATION
    assert all(topics_terms[True][name] for name in (own | DISTILLATION) - NEED_OLD_CLASS_PIXELS), topics_terms
    final = metrics["steps"]["1"]["final_losses"]  # the mean terms of the last epoch, as the run reports them
    assert set(final) - {"grad_norm"} == own | DISTILLATION
    assert all(final[name] > 0 for name in (own | DISTILLATION) - NEED_OLD_CLASS_PIXELS), final


@pytest.mark.parametrize("loss", ["tree-min", "tree-min+margin"])
def test_topics_old_class_terms_are_active_on_pseudo_labelled_old_classes(loss, config_for, topics_terms, tiny_synthetic, tmp_path):
    # at threshold 0.02 the tiny base model's confident pixels become old-class pseudo-labels
    config = config_for("topics", method_options={"hierarchical_loss": loss, "pseudo_threshold": 0.02})
    metrics = train_run(config, tiny_synthetic, tmp_path / "run", 0, 1)
    own = ABLATION_TERMS.get(loss, {"tree_min", "level_ce"})
    assert topics_terms == {False: dict.fromkeys(own, True), True: dict.fromkeys(own | DISTILLATION, True)}
    final = metrics["steps"]["1"]["final_losses"]
    assert all(final[name] > 0 for name in own | DISTILLATION), final


def test_joint_trains_as_many_iterations_as_the_whole_incremental_run(config_for, tiny_synthetic):
    from topics.trainer.methods.joint import joint_epochs

    assert joint_epochs([100, 12, 12], images=40, batch_size=4) == 13  # 124 iterations at 10 per epoch
    assert joint_epochs([5], images=3, batch_size=8) == 5  # fewer images than a batch: one iteration per epoch
    incremental = resolve_plan(config_for("topics"), tiny_synthetic, None)
    joint = resolve_plan(config_for("joint"), tiny_synthetic, None)
    batch = incremental.config.schedule.batch_size
    assert incremental.config.schedule.epochs_base == incremental.config.schedule.epochs_incremental == 1
    total = sum(max(1, len(s.images) // batch) for s in incremental.steps)  # one epoch per step
    (step,) = joint.steps
    assert step.epochs * max(1, len(step.images) // batch) >= total
    assert (step.epochs - 1) * max(1, len(step.images) // batch) < total
    assert step.lr == joint.config.optim.lr_base and step.space.step == incremental.steps[-1].space.step


@pytest.mark.parametrize("options", [{"decision": "path-sum", "pseudo_label_rule": "path-sum"},
                                     {"tree_min_ancestors": "top-level", "level_ce_normalisation": "all-pixels"},
                                     {"level_ce_input": "logits", "level_ce_input_base": "sigmoid"},
                                     {"pseudo_threshold_rule": "class-median", "median_images": 2}])
def test_topics_rule_options_train_a_step_and_are_stored_in_the_checkpoint(options, config_for, topics_terms, tiny_synthetic, tmp_path):
    from topics.trainer.checkpoint import Checkpoint

    train_run(config_for("topics", method_options=options), tiny_synthetic, tmp_path / "run", 0, 1)
    stored = Checkpoint.load(tmp_path / "run" / "step1.pt").config.method_options
    assert {key: stored[key] for key in options} == options
    hierarchical = {"tree_min", "level_ce"}  # each with a gradient on the weights, under these rules too
    assert topics_terms[False] == dict.fromkeys(hierarchical, True)
    assert set(topics_terms[True]) == hierarchical | DISTILLATION
    assert all(topics_terms[True][name] for name in (hierarchical | DISTILLATION) - NEED_OLD_CLASS_PIXELS), topics_terms


def test_level_ce_input_base_applies_to_the_base_step_only(config_for, tiny_synthetic, tmp_path):
    import dataclasses

    from topics.trainer.hierarchical_loss import LevelInput, hierarchical_loss
    from topics.trainer.model import NetOutput

    options = {"level_ce_input_base": "logits", "relation_weight": 0.0, "radius_weight": 0.0, "pseudo_labels": False}
    plan, model, incremental = step_one(config_for, "topics", tiny_synthetic, tmp_path, method_options=options)
    base = dataclasses.replace(incremental, old_model=None)  # the same tree, as a step trained on ground truth only
    generator = torch.Generator().manual_seed(1)
    logits = 3 * torch.randn(2, len(incremental.step.parent), 6, 7, generator=generator, dtype=torch.float64)
    labels = torch.randint(0, len(incremental.step.parent), (2, 6, 7), generator=generator)
    out = NetOutput(logits, torch.zeros(2, 4, 6, 7, dtype=torch.float64), [])
    rules = plan.method.options
    plan.method.prepare(model, incremental, None)

    def expected(level_input):
        return hierarchical_loss(logits, labels, incremental.hierarchy, rules.tree_min_weight, rules.level_ce_weight, rules.tree_min_ancestors,
                                 rules.level_ce_normalisation, level_input, rules.internal_node_weight)["level_ce"]

    torch.testing.assert_close(plan.method.loss(model, out, None, labels, base)["level_ce"], expected(LevelInput.LOGITS))
    torch.testing.assert_close(plan.method.loss(model, out, out, labels, incremental)["level_ce"], expected(LevelInput.SIGMOID))
    assert not torch.isclose(expected(LevelInput.LOGITS), expected(LevelInput.SIGMOID))


@pytest.mark.parametrize("stride", [1, 4])
def test_loss_stride_subsamples_the_labels_the_losses_see(stride, config_for, tiny_synthetic, tmp_path, monkeypatch):
    from topics.trainer.methods.topics import Topics

    seen = []
    original = Topics.loss

    def recording(self, model, out, old_out, labels, ctx):
        seen.append(tuple(labels.shape[-2:]))
        return original(self, model, out, old_out, labels, ctx)

    monkeypatch.setattr(Topics, "loss", recording)
    config = config_for("topics", schedule={"loss_stride": stride})
    train_run(config, tiny_synthetic, tmp_path / "run", 0, 0)
    crop = config.schedule.crop
    assert seen and set(seen) == {(crop[0] // stride, crop[1] // stride)}


@pytest.mark.parametrize(("loss", "flat"), [("flat-bce", True), ("tree-min", False), ("hierarchical-bce", False)])
def test_only_the_flat_bce_ablation_drops_the_taxonomy_nodes(loss, flat, config_for, tiny_synthetic):
    # flat BCE is "no taxonomy": one sigmoid per labelled class; over the tree's internal nodes too,
    # every pixel would be a positive of its ancestors' channels under a loss that knows no tree
    plan = resolve_plan(config_for("topics", method_options={"hierarchical_loss": loss}), tiny_synthetic, None)
    for step in plan.steps:
        assert step.space.flat is flat
        labelled = {name for task in plan.protocol.tasks[: step.space.step + 1] for name in task}
        assert (set(step.space.names) <= labelled | {"void"}) is flat


def test_topics_distillation_is_the_bce_of_old_node_sigmoids_on_background_pixels_only(config_for, tiny_synthetic, tmp_path):
    from topics.trainer.model import NetOutput

    weight = 2.0
    options = {"distillation_weight": weight, "relation_weight": 0.0, "radius_weight": 0.0, "pseudo_labels": False}
    plan, model, ctx = step_one(config_for, "topics", tiny_synthetic, tmp_path, method_options=options)
    num_old, num_new = ctx.step.num_old, len(ctx.step.parent)
    generator = torch.Generator().manual_seed(0)
    old_logits = 3 * torch.randn(2, num_old, 6, 7, generator=generator, dtype=torch.float64)
    logits = torch.cat([old_logits + torch.randn(old_logits.shape, generator=generator, dtype=torch.float64),
                        torch.randn(2, num_new - num_old, 6, 7, generator=generator, dtype=torch.float64)], dim=1).requires_grad_()
    labels = torch.zeros(2, 6, 7, dtype=torch.long)
    labels[:, :3] = num_old  # the step's new class
    labels[0, 5, :2] = 255  # unlabelled
    embedding = torch.zeros(2, 4, 6, 7, dtype=torch.float64)
    plan.method.prepare(model, ctx, None)
    terms = plan.method.loss(model, NetOutput(logits, embedding, []), NetOutput(old_logits, embedding, []), labels, ctx)
    # oracle: w · Σ_c mean over background pixels of −[p log σ(z) + (1 − p) log(1 − σ(z))], p = σ(z_old)
    p, q = torch.sigmoid(old_logits), torch.sigmoid(logits[:, :num_old])
    bce = -(p * torch.log(q) + (1 - p) * torch.log(1 - q)).sum(dim=1)
    background = labels == 0
    torch.testing.assert_close(terms["distillation"], weight * bce[background].mean())
    (grad,) = torch.autograd.grad(terms["distillation"], logits)
    assert grad.permute(1, 0, 2, 3)[:, ~background].abs().max() == 0  # new-class and unlabelled pixels
    assert grad[:, num_old:].abs().max() == 0  # new nodes have no old output to match
    assert grad[:, :num_old].permute(1, 0, 2, 3)[:, background].abs().min() > 0
    # at the old model's own logits the term is at its minimum
    same = torch.cat([old_logits, logits[:, num_old:].detach()], dim=1).requires_grad_()
    at_old = plan.method.loss(model, NetOutput(same, embedding, []), NetOutput(old_logits, embedding, []), labels, ctx)
    torch.testing.assert_close(torch.autograd.grad(at_old["distillation"], same)[0], torch.zeros_like(same), atol=1e-12, rtol=0)


def test_topics_distillation_trains_at_incremental_steps_only(config_for, topics_terms, tiny_synthetic, tmp_path):
    train_run(config_for("topics", method_options={"distillation_weight": 1.0}), tiny_synthetic, tmp_path / "run", 0, 1)
    assert "distillation" not in topics_terms[False]
    assert topics_terms[True]["distillation"], topics_terms
