"""L_rel and L_dist on tiny cases."""

import math

import geoopt.manifolds.stereographic.math as pm
import pytest
import torch

from topics.trainer.radius_loss import old_class_mask, radius_loss
from topics.trainer.relation_loss import offset_plane_distances, relation_loss, relation_positives


def test_offset_plane_distances_are_absolute_geoopt_signed_distances():
    g = torch.Generator().manual_seed(0)
    p = torch.randn(5, 4, generator=g, dtype=torch.float64) * 0.2
    a = torch.randn(5, 4, generator=g, dtype=torch.float64)
    k = torch.tensor(-2.0, dtype=torch.float64)
    oracle = pm.dist2plane(p[:, None], p[None], a[None], k=k, signed=True).abs()
    torch.testing.assert_close(offset_plane_distances(p, a, c=2.0), oracle)


def test_positives_are_the_k_nearest_planes_excluding_self_and_background():
    d = torch.tensor([[0.0, 0.1, 0.2, 0.3, 0.4],
                      [0.01, 0.0, 5.0, 0.3, 0.2],
                      [0.01, 0.5, 0.0, 0.4, 0.9],
                      [0.01, 0.9, 0.8, 0.0, 0.1],
                      [0.01, 0.1, 0.2, 0.3, 0.0]])
    pos = relation_positives(d, top_k=2)
    assert not pos[0].any(), "the background is never an anchor"
    assert pos[:, 0].sum() == 0 and pos.diagonal().sum() == 0
    assert pos[1].nonzero().flatten().tolist() == [3, 4]
    assert pos[2].nonzero().flatten().tolist() == [1, 3]


def test_relation_loss_is_the_infonce_of_the_definition():
    d = torch.tensor([[0.0, 1.0, 2.0, 3.0],
                      [1.0, 0.0, 0.5, 2.0],
                      [2.0, 0.5, 0.0, 1.5],
                      [3.0, 2.0, 1.5, 0.0]])
    pos = torch.zeros(4, 4, dtype=torch.bool)
    pos[1, 2] = pos[2, 1] = pos[3, 2] = True
    tau = 0.07
    expected = []
    for i, p in [(1, 2), (2, 1), (3, 2)]:
        s = 1 - d[i] / d[i].max()
        negatives = [n for n in range(1, 4) if n not in (i, p) and not pos[i, n]]
        num = math.exp(s[p] / tau)
        expected.append(-math.log(num / (num + sum(math.exp(s[n] / tau) for n in negatives))))
    assert relation_loss(d, pos, tau).item() == pytest.approx(sum(expected) / 3, rel=1e-6)


def test_relation_loss_grows_when_a_positive_drifts_away():
    d = torch.tensor([[0.0, 1.0, 1.0, 1.0], [1.0, 0.0, 0.2, 0.9], [1.0, 0.2, 0.0, 0.9], [1.0, 0.9, 0.9, 0.0]])
    pos = relation_positives(d, top_k=1)
    drifted = d.clone()
    drifted[1, 2] = drifted[2, 1] = 0.8
    assert relation_loss(drifted, pos) > relation_loss(d, pos)


def test_radius_loss_counts_only_old_non_background_pixels():
    labels = torch.tensor([[[0, 1], [2, 255]]])  # background, old class 1, new class 2 (num_old = 2), ignore
    new = torch.tensor([[[[1.0, 2.0], [3.0, 4.0]]]])
    old = torch.tensor([[[[5.0, 1.5], [0.0, 0.0]]]])
    assert old_class_mask(labels, 2, (2, 2)).tolist() == [[[False, True], [False, False]]]
    assert radius_loss(new, old, labels, num_old=2).item() == pytest.approx(0.25)
    assert radius_loss(old, old, labels, num_old=2).item() == 0.0
