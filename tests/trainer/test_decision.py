
import numpy as np
import pytest
import torch

from topics.protocol import load_protocol, plan_protocol
from topics.taxonomy import load_taxonomy
from topics.trainer.decision import DecisionRule, candidate_scores, decide, pseudo_labels, stable_logsigmoid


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


def test_path_sum_scores_are_the_logits_summed_along_the_path_and_commute_with_upsampling():
    s = step("7-5-4h", 3)  # with a partly refined parent: its score is its plain path sum
    g = torch.Generator().manual_seed(1)
    z = torch.randn(1, s.num_classes, 3, 4, generator=g, dtype=torch.float64) * 3
    decode = torch.from_numpy(s.decode_matrix)
    scores = candidate_scores(z, decode, DecisionRule.PATH_SUM)
    for row, v in enumerate(s.candidates):
        torch.testing.assert_close(scores[:, row], z[:, np.flatnonzero(s.ancestor_matrix[v])].sum(dim=1))
    up = torch.nn.functional.interpolate(z, size=(9, 13), mode="bilinear", align_corners=False)
    torch.testing.assert_close(candidate_scores(up, decode, DecisionRule.PATH_SUM),
                               torch.nn.functional.interpolate(scores, size=(9, 13), mode="bilinear", align_corners=False))


def test_the_rules_rank_a_deep_leaf_differently():
    # car's path obstacle/dynamic/vehicle/four-wheeled/car at z = 1.5 each: product σ(1.5)^5 = 0.43,
    # sum 7.5; road's path bkg/flat/road at z = 2.0 each: product σ(2)^3 = 0.69, sum 6.0.
    s = step()
    z = torch.full((1, s.num_classes, 1, 1), -8.0)
    z[0, [s.names.index(n) for n in ("obstacle", "dynamic", "vehicle", "four-wheeled", "car")]] = 1.5
    z[0, [s.names.index(n) for n in ("bkg", "flat", "road")]] = 2.0
    decode, candidates = torch.from_numpy(s.decode_matrix), torch.tensor(s.candidates)
    product, p_log = decide(z, decode, candidates, DecisionRule.PATH_PRODUCT)
    summed, s_log = decide(z, decode, candidates, DecisionRule.PATH_SUM)
    assert s.names[product.item()] == "road" and s.names[summed.item()] == "car"
    # confidence of path-sum is σ(sum), computed without overflow
    assert s_log.item() == pytest.approx(float(torch.nn.functional.logsigmoid(torch.tensor(7.5))), abs=1e-5)


def test_pseudo_label_rule_path_sum_keeps_a_deep_leaf_the_product_drops():
    s = step()
    z = torch.full((1, s.num_classes, 1, 1), -8.0)
    z[0, [s.names.index(n) for n in ("obstacle", "dynamic", "vehicle", "four-wheeled", "car")]] = 1.0  # σ(1)^5 = 0.2
    labels = torch.zeros(1, 1, 1, dtype=torch.long)
    decode, candidates = torch.from_numpy(s.decode_matrix), torch.tensor(s.candidates)
    assert pseudo_labels(labels, z, decode, candidates, 0.5, DecisionRule.PATH_PRODUCT).item() == 255
    assert pseudo_labels(labels, z, decode, candidates, 0.5, DecisionRule.PATH_SUM).item() == s.names.index("car")


def hand_made_step():
    """void | bkg → flat → {road, sidewalk}, bkg → sky | car, one task."""
    from topics.protocol import parse_protocol
    from topics.taxonomy import parse_taxonomy

    tree = parse_taxonomy("dataset: cityscapes\nvoid - 0\nbkg -\nflat bkg\nroad flat 7\nsidewalk flat 8\nsky bkg 23\ncar - 26\n")
    protocol = parse_protocol("name: one\ndataset: cityscapes\nsetting: background\ntask: void road sidewalk sky car\n")
    return plan_protocol(protocol, tree)[0]


@pytest.mark.parametrize("rule", list(DecisionRule))
def test_both_rules_on_a_hand_made_tree_match_their_formulas(rule):
    s = hand_made_step()
    bkg, flat, road, sidewalk, sky, car = (s.names.index(n) for n in ("bkg", "flat", "road", "sidewalk", "sky", "car"))
    z = torch.zeros(1, s.num_classes, 1, 1, dtype=torch.float64)
    z[0, [bkg, flat, road, sidewalk, sky, car], 0, 0] = torch.tensor([3.0, 0.5, 1.0, -2.0, 2.0, 4.2], dtype=torch.float64)
    scores = candidate_scores(z, torch.from_numpy(s.decode_matrix), rule)[0, :, 0, 0]
    sig = torch.sigmoid(z[0, :, 0, 0])
    expected = {road: (sig[bkg] * sig[flat] * sig[road]).log(), sky: (sig[bkg] * sig[sky]).log(), car: sig[car].log()}
    if rule is DecisionRule.PATH_SUM:
        expected = {road: z[0, bkg] + z[0, flat] + z[0, road], sky: z[0, bkg] + z[0, sky], car: z[0, car]}
    for channel, value in expected.items():
        assert scores[s.candidates.index(channel)].item() == pytest.approx(float(value))
    predicted, log_prob = decide(z, torch.from_numpy(s.decode_matrix), torch.tensor(s.candidates), rule)
    # product: car σ(4.2) = 0.985 beats sky 0.84 and road 0.51; sum: sky 5.0 beats road 4.5 and car 4.2
    assert s.names[predicted.item()] == ("sky" if rule is DecisionRule.PATH_SUM else "car")


def test_pseudo_label_rules_on_a_hand_made_tree():
    s = hand_made_step()
    bkg, flat, road, car = (s.names.index(n) for n in ("bkg", "flat", "road", "car"))
    z = torch.full((1, s.num_classes, 1, 2), -6.0)
    z[0, [bkg, flat, road], 0, 0] = 0.6  # product σ(0.6)^3 = 0.23, sum 1.8 > 0
    z[0, car, 0, 1] = 0.1  # product 0.52, sum 0.1 > 0: both keep car
    labels = torch.zeros(1, 1, 2, dtype=torch.long)
    decode, candidates = torch.from_numpy(s.decode_matrix), torch.tensor(s.candidates)
    assert pseudo_labels(labels, z, decode, candidates, 0.5, DecisionRule.PATH_PRODUCT).tolist() == [[[255, car]]]
    assert pseudo_labels(labels, z, decode, candidates, 0.5, DecisionRule.PATH_SUM).tolist() == [[[road, car]]]
