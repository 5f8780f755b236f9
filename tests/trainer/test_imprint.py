"""Imprinted new classes: the hyperplane splits the class's mean feature from the others' mean."""

import math

import pytest
import torch
from torch import nn

from topics.label_specs import IGNORE_INDEX
from topics.trainer.heads import EuclideanHead, HyperbolicHead
from topics.trainer.imprint import class_splits, imprint, imprint_new_classes, sampled_features


def along(direction: torch.Tensor, amounts: list[float]) -> torch.Tensor:
    """(1, D, 1, len(amounts)) features s·direction."""
    return torch.stack([s * direction for s in amounts], dim=1)[None, :, None, :]


@pytest.mark.parametrize("make", [lambda: HyperbolicHead(6, 3, curvature=2.0), lambda: EuclideanHead(6, 3)])
def test_imprinted_node_is_positive_on_the_class_side_of_the_midpoint_only(make):
    head = make()
    d = torch.nn.functional.normalize(torch.randn(6, generator=torch.Generator().manual_seed(0)), dim=0)
    scale = head.feature_scale().detach() if isinstance(head, HyperbolicHead) else torch.tensor(1.0)
    imprint(head, [2], d[None].double(), torch.tensor([0.5], dtype=torch.float64))  # the split at u = 0.5·d
    amounts = [-1.0, 0.0, 0.4, 0.6, 1.5, 2.5]
    with torch.no_grad():
        logits = head(along(d, amounts) / scale)[0, 2, 0]
        at_split = head(along(d, [0.5]) / scale)[0, 2, 0, 0]
    assert torch.equal(logits > 0, torch.tensor([a > 0.5 for a in amounts]))
    assert abs(float(at_split)) < 1e-3 * float(logits.abs().max())


def test_imprinted_hyperbolic_node_keeps_the_random_normals_scale_and_its_point_on_the_axis():
    head = HyperbolicHead(64, 2, curvature=2.0)
    d = torch.zeros(64, dtype=torch.float64)
    d[3] = 1.0
    imprint(head, [1], d[None], torch.tensor([0.5], dtype=torch.float64))
    offsets, normals = head.offsets.detach(), head.normals.detach()
    assert math.isclose(float(normals[1].norm()), 1 / math.sqrt(2.0), rel_tol=1e-6)
    # p = expmap0(0.5·d): on the axis, at Euclidean norm tanh(√c·0.5)/√c
    assert math.isclose(float(offsets[1, 3]), math.tanh(math.sqrt(2.0) * 0.5) / math.sqrt(2.0), rel_tol=1e-5)
    assert float(offsets[1].norm()) == pytest.approx(float(offsets[1, 3].abs()), rel=1e-6)


class FixedFeatures(nn.Module):
    """A stand-in network whose embedding is the image itself (and a Euclidean head)."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.head = EuclideanHead(dim, 4)

    def forward_features(self, image):
        return [image]

    def forward_embedding(self, features):
        return features[0]


def test_sampled_features_keep_the_labelled_cells_only():
    image = torch.arange(8.0).view(2, 2, 2)
    label = torch.tensor([[3, 0], [0, IGNORE_INDEX]])
    u, labels = sampled_features(FixedFeatures(2), [(image, label)], images=1)
    torch.testing.assert_close(u, torch.tensor([[0.0, 4.0], [1.0, 5.0], [2.0, 6.0]]))
    assert labels.tolist() == [3, 0, 0]


def test_split_is_the_midpoint_of_the_means_or_the_rest_quantile_where_larger():
    d = torch.tensor([1.0, 0.0])
    u = torch.tensor([[4.0, 1.0], [6.0, -1.0], [0.0, 3.0], [1.0, -3.0], [2.0, 0.0], [-3.0, 0.0]])
    labels = torch.tensor([7, 7, 0, 0, 0, 0])
    direction, split = class_splits(u, labels, [7, 9], rest_quantile=0.0)
    torch.testing.assert_close(direction[0], d.double())
    assert split[0] == pytest.approx((5.0 + 0.0) / 2)  # means 5 and 0 along d
    assert not direction[1].any()  # class 9 has no cell: nothing to imprint
    _, high = class_splits(u, labels, [7], rest_quantile=0.99)
    assert high[0] == pytest.approx(2.5)  # the rest's 0.99-quantile along d (1.94) is below the midpoint
    far = torch.cat([u, torch.tensor([[4.5, 0.0]])])
    _, raised = class_splits(far, torch.cat([labels, torch.tensor([0])]), [7], rest_quantile=0.99)
    assert raised[0] == pytest.approx(4.4)  # now the quantile (rest at -3, 0, 1, 2, 4.5), above the midpoint 2.95


def test_a_class_absent_from_the_sampled_images_keeps_its_initialisation():
    model = FixedFeatures(2)
    before = model.head.weight.detach().clone()
    data = [(torch.ones(2, 2, 2), torch.zeros(2, 2, dtype=torch.long))]
    assert imprint_new_classes(model, data, [3], images=1) == 0
    assert torch.equal(model.head.weight, before)
