"""Checks shared by the tests of the seed-batched RL (tests/test_rl_ppo.py, test_rl_sac.py):
a seed in a batch must end with the bytes it gets alone."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np


def same_bits(a, b) -> bool:
    """Byte-for-byte equality (stricter than ==: tells -0.0 from 0.0, NaN equals itself)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def assert_seed_as_alone(seed: int, batch: tuple[Mapping, np.ndarray, Sequence[Mapping]],
                         alone: tuple[Mapping, np.ndarray, Sequence[Mapping]]) -> None:
    """Seed ``seed`` of a batch run and the same seed run alone: the same actions, the same
    whole state (every ``state_dict`` entry) and the same statistics of every update.

    Both are (state_dict, actions (seeds, ticks, ...), per-update statistics); the alone run
    has one seed."""
    batch_state, batch_actions, batch_stats = batch
    alone_state, alone_actions, alone_stats = alone
    assert same_bits(batch_actions[seed], alone_actions[0])
    for name, value in alone_state.items():
        assert same_bits(batch_state[name][seed], value[0]), name
    assert len(batch_stats) == len(alone_stats)
    for update_batch, update_alone in zip(batch_stats, alone_stats):
        for name in update_alone:
            assert same_bits(update_batch[name][seed], update_alone[name][0]), name
