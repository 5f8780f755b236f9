"""Which training images each incremental step sees.

First, ``VAL_FRACTION`` of the training images is held out as the validation split (seeded random
choice). The rest, the pool, is shared out per step:

- background settings (new classes emerge from the background, overlapped): step t uses every pool
  image that contains at least one pixel of a class labelled in task t (void does not count);
- hierarchical settings: the pool is cut into disjoint random subsets, ``BASE_SHARE`` for the base
  task and equal shares for the increments, so no image is seen under two labelings. (The TOPICS
  reference cuts by sorted file order, i.e. by city; we draw at random with a fixed seed.) When a
  share holds no image of a class its task labels (rare classes in small datasets), one image that
  has it moves in from another share that keeps all its own classes without it.
"""

from __future__ import annotations

import numpy as np

from topics.errors import DataError
from topics.protocol import BASE_SHARE, VAL_FRACTION, Protocol, ProtocolStep, Setting


def split_holdout(num_images: int, seed: int = 0, fraction: float = VAL_FRACTION) -> tuple[np.ndarray, np.ndarray]:
    """(pool, holdout): sorted sample indices; the holdout has round(fraction * N) images."""
    order = np.random.default_rng([seed, 0x5EED]).permutation(num_images)
    count = int(round(fraction * num_images))
    return np.sort(order[count:]), np.sort(order[:count])


def step_images(protocol: Protocol, steps: tuple[ProtocolStep, ...], presence: np.ndarray, pool: np.ndarray,
                seed: int = 0) -> list[np.ndarray]:
    """Per step, the sorted pool indices it trains on. ``presence``: (N, 256) bool id-in-image."""
    if protocol.setting is Setting.HIERARCHICAL:
        return _cover_classes(steps, _disjoint_shares(len(steps), pool, seed), presence, seed)
    subsets = []
    for step in steps:
        task_ids = [i for i in range(256) if step.train_lut[i] in set(step.labelled) - {0}]
        subsets.append(pool[presence[pool][:, task_ids].any(axis=1)] if task_ids else pool[:0])
    return subsets


def _disjoint_shares(num_steps: int, pool: np.ndarray, seed: int) -> list[np.ndarray]:
    order = np.random.default_rng([seed, 0xC0FFEE]).permutation(pool)
    if num_steps == 1:
        return [np.sort(order)]
    base = int(round(BASE_SHARE * len(order)))
    rest = np.array_split(order[base:], num_steps - 1)
    return [np.sort(order[:base])] + [np.sort(part) for part in rest]


def _class_ids(step: ProtocolStep) -> dict[int, list[int]]:
    """Per foreground class the task labels (channel), the dataset ids that train as that class."""
    ids = {channel: [i for i in range(256) if step.train_lut[i] == channel] for channel in step.labelled if channel != 0}
    return {channel: group for channel, group in ids.items() if group}


def _cover_classes(steps: tuple[ProtocolStep, ...], shares: list[np.ndarray], presence: np.ndarray,
                   seed: int) -> list[np.ndarray]:
    """Move single images between disjoint shares so each share holds every class its task labels,
    where the pool allows; donors keep their own classes. Deterministic for a seed."""
    rng = np.random.default_rng([seed, 0xC0DE])
    shares = [list(share) for share in shares]
    needs = [list(_class_ids(step).values()) for step in steps]

    def covered(images: list[int], ids: list[int]) -> bool:
        return bool(images) and bool(presence[images][:, ids].any())

    def borrow(taker: int, ids: list[int]) -> None:
        for donor in rng.permutation(len(shares)):
            if donor == taker:
                continue
            holders = [i for i in shares[donor] if presence[i, ids].any()]
            for image in rng.permutation(holders) if holders else ():
                rest = [i for i in shares[donor] if i != image]
                if all(covered(rest, g) for g in needs[donor] if covered(shares[donor], g)):
                    shares[donor] = rest
                    shares[taker].append(int(image))
                    return

    for taker, groups in enumerate(needs):
        for ids in groups:
            if not covered(shares[taker], ids):
                borrow(taker, ids)
    return [np.sort(np.asarray(share, dtype=np.int64)) for share in shares]


def check_step_coverage(steps: tuple[ProtocolStep, ...], subsets: list[np.ndarray], presence: np.ndarray, where: str) -> None:
    """Every class a task labels must appear in at least one of that step's training images."""
    for step, subset in zip(steps, subsets):
        for channel, ids in _class_ids(step).items():
            if not presence[subset][:, ids].any():
                raise DataError(
                    f"{where}: no training image of step {step.step} contains class {step.names[channel]!r} "
                    f"({len(subset)} images searched); the dataset lacks that step's classes"
                )
