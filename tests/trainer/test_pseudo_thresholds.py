"""The class-median pseudo-label thresholds on a hand-made tree: void | bkg → flat → {road,
sidewalk}, bkg → sky | car (``test_decision.hand_made_step``)."""

import math

import pytest
import torch

from tests.trainer.test_decision import hand_made_step
from topics.trainer.decision import DecisionRule, pseudo_labels
from topics.trainer.model import NetOutput
from topics.trainer.pseudo_thresholds import class_median_log_thresholds


class FixedLogits:
    """An old model whose logits for image i are ``logits[i]`` (the image tensor holds i), at the
    labels' size (``full_logits`` leaves them as they are)."""

    def __init__(self, logits):
        self.logits = logits

    def __call__(self, image):
        logits = self.logits[int(image.flatten()[0])][None]
        return NetOutput(logits, torch.zeros_like(logits), [])


def car_only(step, car_logits):
    """(C, 1, W) logits where car has ``car_logits`` and every other node −8: car's path
    probability is σ(z_car) under either rule (car is a top-level leaf)."""
    z = torch.full((step.num_classes, 1, len(car_logits)), -8.0)
    z[step.names.index("car"), 0] = torch.tensor(car_logits)
    return z


@pytest.mark.parametrize("rule", list(DecisionRule))
def test_class_median_is_the_median_confidence_of_background_pixels_capped_at_tau(rule):
    s = hand_made_step()
    car, road = s.names.index("car"), s.names.index("road")
    logit = [math.log(p / (1 - p)) for p in (0.1, 0.2, 0.3, 0.9, 0.05)]
    images = [car_only(s, logit[:3]), car_only(s, logit[3:])]
    labels = [torch.zeros(1, 3, dtype=torch.long), torch.tensor([[0, road]])]  # the 0.05 pixel is labelled road
    data = [(torch.full((3, 1, 3), float(i)), labels[i]) for i in range(2)]
    decode, candidates = torch.from_numpy(s.decode_matrix), torch.tensor(s.candidates)
    log_tau = class_median_log_thresholds(FixedLogits(images), data, decode, candidates, rule, 0.5, s.num_classes, 8)
    # car predicts the 4 background pixels 0.1, 0.2, 0.3, 0.9: torch's median is the lower middle, 0.2
    assert log_tau[car].item() == pytest.approx(math.log(0.2), abs=1e-5)
    assert log_tau[road].item() == pytest.approx(math.log(0.5))  # never predicted: τ
    confident = class_median_log_thresholds(FixedLogits(images), data, decode, candidates, rule, 0.15, s.num_classes, 8)
    assert confident[car].item() == pytest.approx(math.log(0.15))  # the median is above τ: τ


def test_pseudo_labels_use_the_threshold_of_the_predicted_class():
    s = hand_made_step()
    bkg, flat, road, sky, car = (s.names.index(n) for n in ("bkg", "flat", "road", "sky", "car"))
    z = torch.full((1, s.num_classes, 1, 3), -6.0)
    z[0, car, 0, 0] = math.log(0.3 / 0.7)  # car 0.3
    z[0, [bkg, flat, road], 0, 1] = 0.6  # road σ(0.6)^3 = 0.23
    z[0, car, 0, 2] = math.log(0.3 / 0.7)
    labels = torch.tensor([[[0, 0, sky]]])  # the labelled third pixel keeps its label
    decode, candidates = torch.from_numpy(s.decode_matrix), torch.tensor(s.candidates)
    log_tau = torch.full((s.num_classes,), math.log(0.5))
    log_tau[car] = math.log(0.25)
    rule = DecisionRule.PATH_PRODUCT
    assert pseudo_labels(labels, z, decode, candidates, 0.5, rule).tolist() == [[[255, 255, sky]]]
    assert pseudo_labels(labels, z, decode, candidates, 0.5, rule, log_tau).tolist() == [[[car, 255, sky]]]
