"""The quad-restricted decision (7 candidates per quad of cells) against the exact one: every
candidate's score upsampled bilinearly (half-pixel centres), then the argmax."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from topics.data.scene import render_scene
from topics.export.reference import preprocess
from topics.trainer.checkpoint import Checkpoint
from topics.trainer.config import MODEL_SIZES
from topics.trainer.decision import candidate_scores, quad_restricted_max
from topics.trainer.model import SegmentationNet

GOLDEN = Path(__file__).parents[1] / "fixtures" / "golden"
SIZES = [(64, 128), (97, 131), (256, 512)]  # odd sizes too: the quads do not tile the image evenly


def exact(scores: torch.Tensor, size: tuple[int, int]) -> tuple[torch.Tensor, torch.Tensor]:
    return F.interpolate(scores, size=size, mode="bilinear", align_corners=False).max(dim=1)


@pytest.mark.parametrize("size", [(56, 72), (31, 45), (7, 9)])
def test_with_three_candidates_every_one_is_a_slot_so_the_decision_is_exact(size):
    # i.i.d. noise is the hardest input for a restricted search; with 3 candidates top-3 holds all
    scores = torch.randn(2, 3, 7, 9, generator=torch.Generator().manual_seed(0)) * 5
    best, index = quad_restricted_max(scores, size)
    exact_best, exact_index = exact(scores, size)
    assert torch.equal(index, exact_index)
    torch.testing.assert_close(best, exact_best, atol=1e-5, rtol=0)


def test_best_is_the_exact_bilinear_score_of_the_chosen_candidate():
    scores = torch.randn(1, 40, 6, 11, generator=torch.Generator().manual_seed(1)) * 5
    best, index = quad_restricted_max(scores, (45, 83))
    full = F.interpolate(scores, size=(45, 83), mode="bilinear", align_corners=False)
    torch.testing.assert_close(best, full.gather(1, index[:, None])[:, 0], atol=1e-5, rtol=1e-5)
    assert bool((best <= full.amax(dim=1) + 1e-4).all())


def model_scores(model: SegmentationNet, decode: torch.Tensor, size: tuple[int, int], seed: int) -> torch.Tensor:
    image = render_scene(np.random.default_rng((11, seed)), *size).image
    with torch.no_grad():
        logits = model(preprocess(torch.from_numpy(image[None]))).logits
    return candidate_scores(logits, decode)


def agreement(model: SegmentationNet, decode: torch.Tensor) -> float:
    agree = total = 0
    for seed, size in enumerate(SIZES):
        scores = model_scores(model, decode, size, seed)
        agree += int((quad_restricted_max(scores, size)[1] == exact(scores, size)[1]).sum())
        total += size[0] * size[1]
    return agree / total


@pytest.fixture(scope="module")
def golden():
    checkpoint = Checkpoint.load(GOLDEN / "topics-14-1-step1.pt")
    return checkpoint, torch.from_numpy(checkpoint.class_space().decode_matrix).float()


def test_trained_model_decides_as_the_exact_decision_on_999_per_mille_of_pixels(golden):
    checkpoint, decode = golden
    assert agreement(checkpoint.build_model().eval(), decode) >= 0.999


@pytest.mark.parametrize("preset", list(MODEL_SIZES))
def test_random_weight_models_decide_as_the_exact_decision_on_999_per_mille_of_pixels(golden, preset):
    checkpoint, decode = golden
    config = dataclasses.replace(checkpoint.config.model, size=preset, **MODEL_SIZES[preset])
    torch.manual_seed(0)
    model = SegmentationNet(config, checkpoint.class_space().num_classes).eval()
    assert agreement(model, decode) >= 0.999
