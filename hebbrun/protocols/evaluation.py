"""Evaluating a policy on a batched env: every episode at once, finished ones masked."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def evaluate_batched(act: Callable[[np.ndarray], np.ndarray], batch) -> dict[str, np.ndarray]:
    """Run one episode on every cart of ``batch`` (a DoublePendulumBatch) at once.

    Args:
        act: maps observations (B, 6) to actions (B,) (e.g. a learner's ``policy(index)``);
            finished carts keep stepping but are masked out.
    Returns:
        ``return``, ``length`` and ``balanced`` (reached the horizon) per cart.
    """
    obs = batch.reset()
    alive = np.ones(batch.batch_size, dtype=bool)
    length = np.zeros(batch.batch_size, dtype=np.int64)
    balanced = np.zeros(batch.batch_size, dtype=bool)
    while alive.any():
        obs, _, terminated, truncated = batch.step(act(obs))
        length += alive
        balanced |= alive & truncated
        alive &= ~(terminated | truncated)
    return {"return": length.astype(np.float64), "length": length, "balanced": balanced}
