"""Loss semantics on hand-made trees, against a brute-force numpy reference."""

import numpy as np
import pytest
import torch

from topics.trainer.hierarchical_loss import hierarchical_loss, level_cross_entropy, tree_min_loss
from topics.trainer.hierarchy import Hierarchy, ancestor_min, descendant_max, rows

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


def reference_tree_min(z, labels):
    """Per level: mean over valid pixels and the level's nodes; summed over levels."""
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
                if v in ancestors_of(label):
                    terms.append(-np.log(min(sig[b, u, y, x] for u in ancestors_of(v))))
                else:
                    terms.append(-np.log(1 - max(sig[b, u, y, x] for u in descendants_of(v))))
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
