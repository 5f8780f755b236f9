import itertools

import numpy as np
import pytest
import torch

from topics.protocol import load_protocol, plan_protocol
from topics.taxonomy import load_taxonomy
from topics.trainer.decision import candidate_scores, decide, pseudo_labels, stable_logsigmoid


def step(name="14-1", index=0):
    return plan_protocol(load_protocol(name, "cityscapes"), load_taxonomy("h6", "cityscapes"))[index]


def test_stable_logsigmoid_matches_the_closed_form_and_its_asymptotes():
    moderate = torch.linspace(-30, 30, 121, dtype=torch.float64)
    torch.testing.assert_close(stable_logsigmoid(moderate.float()), torch.log(torch.sigmoid(moderate)).float())
    # log σ(z) → z for z → −∞ and → −exp(−z) ≈ 0 for z → +∞; the naive log(sigmoid(z)) gives −inf below about −104.
    huge = torch.tensor([-1e30, -3e38, -200.0, 200.0, 1e30])
    torch.testing.assert_close(stable_logsigmoid(huge), torch.tensor([-1e30, -3e38, -200.0, 0.0, 0.0]))


def test_candidate_scores_stay_finite_for_huge_logits_of_either_sign():
    s = step()
    z = torch.full((1, s.num_classes, 1, 2), 1e30)
    z[..., 1] = -1e30
    assert torch.isfinite(candidate_scores(z, torch.from_numpy(s.decode_matrix))).all()


def test_leaf_score_is_the_product_of_path_sigmoids():
    s = step()
    g = torch.Generator().manual_seed(0)
    z = torch.randn(1, s.num_classes, 2, 3, generator=g, dtype=torch.float64) * 3
    scores = candidate_scores(z, torch.from_numpy(s.decode_matrix))
    sig = torch.sigmoid(z)
    for row, v in enumerate(s.candidates):
        path = np.flatnonzero(s.ancestor_matrix[v])
        expected = torch.log(torch.prod(sig[:, path], dim=1))
        torch.testing.assert_close(scores[:, row], expected)


def test_decision_is_the_argmax_over_the_step_candidates_only():
    s = step()
    z = torch.full((1, s.num_classes, 1, 1), -5.0)
    truck_like = s.names.index("four-wheeled")
    z[0, truck_like] = 10.0  # an internal node scoring high is never predicted itself
    car = s.names.index("car")
    z[0, [s.names.index(n) for n in ("obstacle", "dynamic", "vehicle")]] = 10.0
    z[0, car] = 3.0
    predicted, log_prob = decide(z, torch.from_numpy(s.decode_matrix), torch.tensor(s.candidates))
    assert predicted.item() == car
    assert log_prob.item() < 0


def test_partly_refined_parent_keeps_the_none_of_its_known_children_share():
    s = step("7-5-4h", 3)
    vehicle, four = s.names.index("vehicle"), s.names.index("four-wheeled")
    z = torch.zeros(1, s.num_classes, 1, 1, dtype=torch.float64)
    z[0, four] = 2.0
    scores = candidate_scores(z, torch.from_numpy(s.decode_matrix))
    path = np.flatnonzero(s.ancestor_matrix[vehicle])
    expected = torch.log(torch.sigmoid(z[0, path, 0, 0]).prod() * (1 - torch.sigmoid(torch.tensor(2.0, dtype=torch.float64))))
    assert scores[0, s.candidates.index(vehicle), 0, 0].item() == pytest.approx(expected.item())


def test_pseudo_labels_fill_confident_background_pixels_only():
    s = step("14-1", 0)
    road = s.names.index("road")
    z = torch.full((1, s.num_classes, 1, 4), -6.0)
    bkg_path = [s.names.index(n) for n in ("bkg", "flat", "road")]
    z[0, bkg_path, 0, 0] = 8.0  # confident road
    z[0, bkg_path, 0, 1] = 0.3  # unconfident road (path probability about 0.22)
    z[0, bkg_path, 0, 2] = 8.0  # confident, but the pixel carries a new-class label
    labels = torch.tensor([[[0, 0, 7, 255]]])
    out = pseudo_labels(labels, z, torch.from_numpy(s.decode_matrix), torch.tensor(s.candidates), 0.5)
    assert out.tolist() == [[[road, 255, 7, 255]]]
