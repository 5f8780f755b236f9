"""Loss semantics on hand-made trees, against a brute-force numpy reference."""

import numpy as np
import pytest
import torch

from topics.trainer.hierarchical_loss import AncestorSet, LevelInput, LevelNormalisation, hierarchical_loss, level_cross_entropy, tree_min_loss
from topics.trainer.hierarchy import Hierarchy, ancestor_min, descendant_max, rows, top_ancestor_min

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


def test_minimum_runs_over_every_ancestor_not_only_the_top_one(tree):
    z = np.full((1, 7, 1, 1), 8.0)
    z[0, 2] = -8.0  # flat, an intermediate ancestor of road, is low
    labels = np.array([[[3]]])
    low = ancestor_min(rows(torch.tensor(z)), tree)
    assert low[3, 0].item() == -8.0, "road's minimum sees flat"
    assert tree_min_loss(torch.tensor(z), torch.tensor(labels), tree).item() > 2.0


def test_maximum_runs_over_every_descendant(tree):
    z = np.full((1, 7, 1, 1), -8.0)
    z[0, 4] = 6.0  # sidewalk is high
    high = descendant_max(rows(torch.tensor(z)), tree)
    assert high[1, 0].item() == 6.0 and high[2, 0].item() == 6.0, "bkg and flat see their descendant sidewalk"
    assert high[5, 0].item() == -8.0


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
    low = top_ancestor_min(rows(torch.tensor(z)), tree)
    assert low[3, 0].item() == 8.0, "road's minimum over {road, bkg} does not see flat"
    z[0, 1] = -3.0
    assert top_ancestor_min(rows(torch.tensor(z)), tree)[3, 0].item() == -3.0
    assert top_ancestor_min(rows(torch.tensor(z)), tree)[1, 0].item() == -3.0, "a level-1 node is its own top ancestor"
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
