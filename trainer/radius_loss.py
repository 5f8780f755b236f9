"""L_dist, hyperbolic distance correlation (TOPICS §III-E): old-class features keep their radius.

On pixels whose (pseudo-)label is an old, non-background class, the geodesic distance of the
feature to the origin, d0(x) = (2/√c) artanh(√c‖x‖), should not change between the old and the new
model: L_dist = mean over those pixels of (d0(x_old) − d0(x_new))². Labels are taken at the
feature resolution by nearest-neighbour downsampling. (The reference divides by all pixels; we
average over the old-class pixels the loss is defined on.)
"""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor

from topics.label_specs import IGNORE_INDEX
from topics.trainer.reduction import masked_mean


def old_class_mask(labels: Tensor, num_old: int, size: tuple[int, int]) -> Tensor:
    """(B, h, w) bool at feature size: label is an old channel other than the background."""
    small = F.interpolate(labels[:, None].float(), size=size, mode="nearest")[:, 0].long()
    return (small > 0) & (small < num_old) & (small != IGNORE_INDEX)


def radius_loss(radius_new: Tensor, radius_old: Tensor, labels: Tensor, num_old: int) -> Tensor:
    """radius_*: (B, 1, h, w) distances to the origin; labels (B, H, W) channel ids."""
    mask = old_class_mask(labels, num_old, radius_new.shape[-2:])
    return masked_mean((radius_new[:, 0] - radius_old[:, 0].detach()) ** 2, mask)
