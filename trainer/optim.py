"""Riemannian SGD for parameters on the Poincaré ball, plain SGD (Nesterov) for the rest, and the
poly learning-rate schedule.

For a ball parameter p (rows are points) the step is: g = ∇ + wd·p (Euclidean weight decay, as in
geoopt), the Riemannian gradient r = g·(1 − c‖p‖²)²/4, Nesterov momentum on r, then the retraction
p ← project(p − lr·step). The momentum buffer is kept in ball coordinates without parallel
transport; transport would change the update only at second order in the step size.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
from torch import nn

from topics.trainer import poincare


class RiemannianSGD(torch.optim.Optimizer):
    """SGD whose parameter groups may carry ``curvature`` (a float: a Poincaré-ball group)."""

    def __init__(self, groups: Iterable[dict], lr: float, momentum: float, weight_decay: float, nesterov: bool = True) -> None:
        defaults = {"lr": lr, "momentum": momentum, "weight_decay": weight_decay, "nesterov": nesterov, "curvature": None}
        super().__init__(list(groups), defaults)

    @torch.no_grad()
    def step(self, closure=None):  # noqa: D102 - torch.optim contract
        for group in self.param_groups:
            c = group["curvature"]
            for p in group["params"]:
                if p.grad is None:
                    continue
                grad = p.grad.add(p, alpha=group["weight_decay"]) if group["weight_decay"] else p.grad.clone()
                if c is not None:
                    grad = poincare.riemannian_gradient(p, grad, c=c)
                if group["momentum"]:
                    state = self.state[p]
                    buf = state.get("momentum_buffer")
                    if buf is None:
                        buf = state["momentum_buffer"] = grad.clone()
                    else:
                        buf.mul_(group["momentum"]).add_(grad)
                    grad = grad.add(buf, alpha=group["momentum"]) if group["nesterov"] else buf
                p.add_(grad, alpha=-group["lr"])
                if c is not None:
                    p.copy_(poincare.project(p, c=c, dim=-1))
        return None


def build_optimizer(model: nn.Module, ball_params: list[nn.Parameter], curvature: float, lr: float,
                    momentum: float, weight_decay: float) -> RiemannianSGD:
    """One group for the ball parameters (with ``curvature``), one for everything else."""
    ball_ids = {id(p) for p in ball_params}
    euclidean = [p for p in model.parameters() if p.requires_grad and id(p) not in ball_ids]
    groups = [{"params": euclidean}]
    if ball_params:
        groups.append({"params": ball_params, "curvature": curvature})
    return RiemannianSGD(groups, lr=lr, momentum=momentum, weight_decay=weight_decay)


def poly_lambda(total_iterations: int, power: float):
    """lr factor (1 − it / total)^power for the LambdaLR scheduler, stepped every iteration."""
    total = max(1, total_iterations)
    return lambda it: max(0.0, 1.0 - min(it, total) / total) ** power
