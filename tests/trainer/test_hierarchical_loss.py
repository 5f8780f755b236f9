"""Loss semantics on hand-made trees, against a brute-force numpy reference."""

import numpy as np
import pytest
import torch

from topics.trainer.hierarchical_loss import AncestorSet, LevelInput, LevelNormalisation, hierarchical_loss, level_cross_entropy, tree_min_loss
from topics.trainer.hierarchy import Hierarchy, descendant_max, label_paths, level_rows, path_minimum, path_top_minimum

# channels: 0 void, 1 bkg, 2 flat (bkg), 3 road (flat), 4 sidewalk (flat), 5 sky (bkg), 6 car
PARENT = np.array([-1, -1, 1, 2, 2, 1, -1])


def ancestors_of(c):
    out = [c]
    while PARENT[out[-1]] >= 0:
        out.append(PARENT[out[-1]])
    return set(out)


def descendants_of(c):
    return {d for d in range(len(PARENT)) if c in ancestors_of(d)}


def depth_of(c):
    return len(ancestors_of(c))


def reference_tree_min(z, labels, internal_weight=1.0):
    """Per level: mean over valid pixels and the level's nodes (internal nodes' terms times
    ``internal_weight``); summed over levels."""
    sig = 1 / (1 + np.exp(-z))
    total = 0.0
    for d in sorted({depth_of(c) for c in range(len(PARENT))}):
        nodes = [c for c in range(len(PARENT)) if depth_of(c) == d]
        terms = []
        for b, y, x in np.ndindex(*labels.shape):
            label = labels[b, y, x]
            if label == 255:
                continue
            for v in nodes:
                weight = internal_weight if len(descendants_of(v)) > 1 else 1.0
                if v in ancestors_of(label):
                    terms.append(-weight * np.log(min(sig[b, u, y, x] for u in ancestors_of(v))))
                else:
                    terms.append(-weight * np.log(1 - max(sig[b, u, y, x] for u in descendants_of(v))))
        total += np.sum(terms) / (len(terms) / len(nodes)) / len(nodes)
    return total


@pytest.fixture
def tree():
    return Hierarchy.from_parents(PARENT)


def test_tree_min_matches_the_brute_force_definition(tree):
    rng = np.random.default_rng(0)
    z = rng.normal(0, 2, (2, 7, 3, 4))
    labels = rng.choice([0, 3, 4, 5, 6, 255], (2, 3, 4))
    ours = tree_min_loss(torch.tensor(z), torch.tensor(labels), tree)
    assert ours.item() == pytest.approx(reference_tree_min(z, labels), rel=1e-9)


@pytest.mark.parametrize("weight", [0.0, 0.25])
def test_internal_node_weight_scales_only_the_terms_of_nodes_with_children(tree, weight):
    rng = np.random.default_rng(2)
    z = rng.normal(0, 2, (2, 7, 3, 4))
    labels = rng.choice([0, 3, 4, 5, 6, 255], (2, 3, 4))
    ours = tree_min_loss(torch.tensor(z), torch.tensor(labels), tree, internal_weight=weight)
    assert ours.item() == pytest.approx(reference_tree_min(z, labels, weight), rel=1e-9)
    assert ours.item() < tree_min_loss(torch.tensor(z), torch.tensor(labels), tree).item()


def minima_on_path(z, label, tree, minimum=path_minimum):
    """The path minima of one pixel labelled ``label``: {channel on the path: its minimum}."""
    rows, real = label_paths(torch.tensor([label]), tree)
    low = minimum(level_rows(torch.tensor(z), tree).gather(0, rows))
    return {int(tree.order[r]): low[i, 0].item() for i, r in enumerate(rows[:, 0]) if real[i, 0]}


def test_label_paths_list_the_inclusive_ancestors_from_the_top(tree):
    rows, real = label_paths(torch.tensor([3, 6, 5]), tree)
    channels = [[int(tree.order[r]) for r, keep in zip(rows[:, n], real[:, n]) if keep] for n in range(3)]
    assert channels == [[1, 2, 3], [6], [1, 5]]


def test_minimum_runs_over_every_ancestor_not_only_the_top_one(tree):
    z = np.full((1, 7, 1, 1), 8.0)
    z[0, 2] = -8.0  # flat, an intermediate ancestor of road, is low
    labels = np.array([[[3]]])
    assert minima_on_path(z, 3, tree) == {1: 8.0, 2: -8.0, 3: -8.0}, "road's minimum sees flat"
    assert tree_min_loss(torch.tensor(z), torch.tensor(labels), tree).item() > 2.0


def test_maximum_runs_over_every_descendant(tree):
    z = np.full((1, 7, 1, 1), -8.0)
    z[0, 4] = 6.0  # sidewalk is high
    high = descendant_max(level_rows(torch.tensor(z), tree), tree)[tree.row_of, 0]
    assert high[1].item() == 6.0 and high[2].item() == 6.0, "bkg and flat see their descendant sidewalk"
    assert high[5].item() == -8.0 and high[4].item() == 6.0


def test_ignored_pixels_do_not_change_the_loss(tree):
    rng = np.random.default_rng(1)
    z = torch.tensor(rng.normal(size=(1, 7, 2, 2)), requires_grad=True)
    labels = torch.tensor([[[3, 255], [6, 255]]])
    loss = sum(hierarchical_loss(z, labels, tree).values())
    loss.backward()
    assert torch.all(z.grad[..., 1] == 0)
    z2 = z.detach().clone()
    z2[..., 1] = 100.0
    assert sum(hierarchical_loss(z2, labels, tree).values()).item() == pytest.approx(loss.item())


def test_level_cross_entropy_uses_the_label_ancestor_on_each_level(tree):
    z = torch.zeros(1, 7, 1, 1, dtype=torch.float64)
    labels = torch.tensor([[[3]]])
    # level 1 has void, bkg, car; level 2 flat, sky; level 3 road, sidewalk; with equal scores each
    # level's cross-entropy is log(n)
    assert level_cross_entropy(z, labels, tree).item() == pytest.approx(np.log(3) + np.log(2) + np.log(2))
    labels_void = torch.tensor([[[0]]])
    assert level_cross_entropy(z, labels_void, tree).item() == pytest.approx(np.log(3)), "no target below level 1"


def test_loss_decreases_along_its_gradient_and_is_finite_for_huge_logits(tree):
    labels = torch.tensor([[[3, 5], [6, 0]]])
    z = torch.zeros(1, 7, 2, 2, requires_grad=True)
    loss = sum(hierarchical_loss(z, labels, tree).values())
    loss.backward()
    with torch.no_grad():
        after = sum(hierarchical_loss(z - 0.1 * z.grad, labels, tree).values())
    assert after < loss
    huge = torch.full((1, 7, 2, 2), 1e30, requires_grad=True)
    value = sum(hierarchical_loss(huge, labels, tree).values())
    value.backward()
    assert torch.isfinite(value) and torch.isfinite(huge.grad).all()


def test_top_level_ancestor_set_skips_intermediate_ancestors(tree):
    # road's ancestors: flat (intermediate, low) and bkg (top level, high)
    z = np.full((1, 7, 1, 1), 8.0)
    z[0, 2] = -8.0
    assert minima_on_path(z, 3, tree, path_top_minimum)[3] == 8.0, "road's minimum over {road, bkg} does not see flat"
    z[0, 1] = -3.0
    assert minima_on_path(z, 3, tree, path_top_minimum) == {1: -3.0, 2: -8.0, 3: -3.0}, "a level-1 node is its own top ancestor"
    labels = torch.tensor([[[3]]])
    everyone = tree_min_loss(torch.tensor(z), labels, tree, AncestorSet.ALL)
    top_only = tree_min_loss(torch.tensor(z), labels, tree, AncestorSet.TOP_LEVEL)
    assert top_only < everyone


def test_level_cross_entropy_over_all_pixels_counts_ignored_and_unreached_pixels(tree):
    z = torch.zeros(1, 7, 1, 4, dtype=torch.float64)
    labels = torch.tensor([[[3, 0, 255, 255]]])
    reached = level_cross_entropy(z, labels, tree, LevelNormalisation.REACHED)
    every = level_cross_entropy(z, labels, tree, LevelNormalisation.ALL_PIXELS)
    # level 1: road and void reach it (2 of 4 pixels); levels 2 and 3: road only (1 of 4)
    assert reached.item() == pytest.approx(np.log(3) + np.log(2) + np.log(2))
    assert every.item() == pytest.approx(2 / 4 * np.log(3) + 1 / 4 * np.log(2) + 1 / 4 * np.log(2))


def test_level_cross_entropy_on_logits_is_a_softmax_over_the_descendant_maxima(tree):
    z = torch.zeros(1, 7, 1, 1, dtype=torch.float64)
    z[0, :, 0, 0] = torch.tensor([0.0, 1.0, 2.0, 4.0, -1.0, 0.5, -2.0], dtype=torch.float64)
    labels = torch.tensor([[[4]]])  # sidewalk: ancestors bkg (level 1), flat (level 2), itself (level 3)
    maxima = {0: 0.0, 1: 4.0, 6: -2.0, 2: 4.0, 5: 0.5, 3: 4.0, 4: -1.0}  # max over each node's descendants
    expected = 0.0
    for level, target in (([0, 1, 6], 1), ([2, 5], 2), ([3, 4], 4)):
        values = torch.tensor([maxima[v] for v in level], dtype=torch.float64)
        expected -= torch.log_softmax(values, dim=0)[level.index(target)].item()
    got = level_cross_entropy(z, labels, tree, LevelNormalisation.REACHED, LevelInput.LOGITS)
    assert got.item() == pytest.approx(expected)
    on_sigmoids = level_cross_entropy(z, labels, tree, LevelNormalisation.REACHED, LevelInput.SIGMOID)
    uniform = np.log(3) + 2 * np.log(2)  # the loss of equal scores on every level
    assert abs(on_sigmoids.item() - uniform) < 0.6, "sigmoid inputs in [0, 1] keep the softmax nearly flat"
    assert abs(got.item() - uniform) > 2.0


def brute_force_loss(z, labels, ancestors, internal_weight, normalisation, level_input):
    """L_hier from the definitions, node by node with explicit ancestor and descendant sets:
    differentiable, so it is also the oracle for the gradient."""
    flat = labels.reshape(-1)
    valid = flat != 255
    zr = z.transpose(0, 1).reshape(z.shape[1], -1)
    depths = sorted({depth_of(c) for c in range(len(PARENT))})
    top = {c: max(ancestors_of(c), key=lambda a: -depth_of(a)) for c in range(len(PARENT))}
    high = {v: torch.stack([zr[u] for u in descendants_of(v)]).amax(0) for v in range(len(PARENT))}
    tree_min = z.new_zeros(())
    level_ce = z.new_zeros(())
    for d in depths:
        nodes = [c for c in range(len(PARENT)) if depth_of(c) == d]
        per_pixel = z.new_zeros(flat.shape)
        for v in nodes:
            lows = ancestors_of(v) if ancestors == AncestorSet.ALL else {v, top[v]}
            low = torch.stack([zr[u] for u in lows]).amin(0)
            positive = torch.tensor([v in ancestors_of(int(y)) if y != 255 else False for y in flat])
            term = torch.where(positive, torch.nn.functional.softplus(-low), torch.nn.functional.softplus(high[v]))
            weight = internal_weight if len(descendants_of(v)) > 1 else 1.0
            per_pixel = per_pixel + weight * term / len(nodes)
        tree_min = tree_min + (per_pixel * valid).sum() / valid.sum()
        if len(nodes) < 2:
            continue
        scores = torch.stack([high[v] for v in nodes])
        scores = torch.sigmoid(scores) if level_input == LevelInput.SIGMOID else scores
        log_p = torch.log_softmax(scores, 0)
        loss = z.new_zeros(())
        reached = 0
        for n, y in enumerate(flat.tolist()):
            hit = [i for i, v in enumerate(nodes) if y != 255 and v in ancestors_of(y)]
            if hit:
                loss = loss - log_p[hit[0], n]
                reached += 1
        level_ce = level_ce + loss / (flat.numel() if normalisation == LevelNormalisation.ALL_PIXELS else max(reached, 1))
    return 5.0 * tree_min + level_ce


@pytest.mark.parametrize("ancestors", list(AncestorSet))
@pytest.mark.parametrize("normalisation", list(LevelNormalisation))
@pytest.mark.parametrize("level_input", list(LevelInput))
@pytest.mark.parametrize("internal_weight", [0.0, 1.0])
def test_loss_and_gradient_match_the_definitions_for_every_option(tree, ancestors, normalisation, level_input, internal_weight):
    rng = np.random.default_rng(5)
    z = torch.tensor(rng.normal(0, 2, (2, 7, 2, 3)), requires_grad=True)
    labels = torch.tensor(rng.choice([0, 2, 3, 4, 5, 6, 255], (2, 2, 3)))
    ours = sum(hierarchical_loss(z, labels, tree, ancestors=ancestors, normalisation=normalisation, level_input=level_input,
                                 internal_weight=internal_weight).values())
    (grad,) = torch.autograd.grad(ours, z)
    expected = brute_force_loss(z, labels, ancestors, internal_weight, normalisation, level_input)
    (expected_grad,) = torch.autograd.grad(expected, z)
    assert ours.item() == pytest.approx(expected.item(), rel=1e-9)
    torch.testing.assert_close(grad, expected_grad, rtol=1e-7, atol=1e-10)


def test_the_gradient_of_a_tied_maximum_goes_to_one_node_itself_first_then_its_first_child(tree):
    z = torch.full((7, 1), -8.0, dtype=torch.float64)
    z[tree.row_of[[3, 4]]] = 6.0  # road and sidewalk tie as the maximum under flat and bkg
    z.requires_grad_(True)
    (grad,) = torch.autograd.grad(descendant_max(z, tree), z, torch.ones(7, 1, dtype=torch.float64))
    by_channel = {int(tree.order[r]): grad[r, 0].item() for r in range(7)}
    # road takes its own, flat's and bkg's gradient; sidewalk only its own; void, sky and car their own
    assert by_channel == {0: 1.0, 1: 0.0, 2: 0.0, 3: 3.0, 4: 1.0, 5: 1.0, 6: 1.0}
    equal = torch.zeros(7, 1, dtype=torch.float64, requires_grad=True)
    (grad,) = torch.autograd.grad(descendant_max(equal, tree), equal, torch.arange(1.0, 8.0, dtype=torch.float64)[:, None])
    assert grad[:, 0].tolist() == list(range(1, 8)), "on a full tie every node keeps its own gradient"
