"""Novelty buffer (eq. 2-5): exact semantics against a brute-force reference."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from hebbrun.agents.novelty_buffer import BatchNoveltyBuffer, NoveltyBuffer
from hebbrun.agents.raahn import RaahnConfig
from hebbrun.agents.rules import experience_distance, novelty_score


@numba.njit
def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Every eq. 2-5 distance of the rows of a to the rows of b (the named function)."""
    out = np.empty((a.shape[0], b.shape[0]))
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            out[i, j] = experience_distance(a[i], b[j])
    return out


def _score_from_row(row: np.ndarray, k: int) -> float:
    """Eq. 2-5 novelty from all of an experience's distances to the others."""
    return novelty_score(np.sort(row), len(row), k)


class BruteForceBuffer:
    """Recomputes every score from scratch at every step: the specification."""

    def __init__(self, capacity: int, k: int, dim: int):
        self.capacity, self.k = capacity, k
        self.experiences = np.zeros((0, dim))

    def scores(self) -> np.ndarray:
        n = len(self.experiences)
        d = _distances(self.experiences, self.experiences)
        np.fill_diagonal(d, np.inf)  # "other" experiences only: the n - 1 finite ones
        nearest = np.sort(d, axis=1)
        return np.array([novelty_score(row, n - 1, self.k) for row in nearest])

    def add(self, x: np.ndarray) -> bool:
        n = len(self.experiences)
        if n < self.capacity:
            self.experiences = np.vstack([self.experiences, x])
            return True
        candidate = _score_from_row(_distances(x[None], self.experiences)[0], self.k)
        scores = self.scores()
        least = int(np.argmin(scores))  # first index among equal scores
        if candidate > scores[least]:
            self.experiences[least] = x
            return True
        return False


def _stream(rng: np.random.Generator, n: int, dim: int) -> np.ndarray:
    """Rangefinder-like inputs: many exact zeros and duplicates, plus continuous values."""
    x = rng.uniform(0, 1, (n, dim)) * (rng.uniform(0, 1, (n, dim)) < 0.4)
    x[rng.uniform(0, 1, n) < 0.2] = 0.0
    x = np.round(x, 2)  # many exact ties
    return x


@pytest.mark.parametrize("capacity,k,n", [(40, 5, 2500), (25, 20, 600), (8, 20, 200)])
def test_matches_brute_force(capacity, k, n):
    rng = np.random.default_rng(capacity)
    stream = _stream(rng, n, 11)
    fast, reference = NoveltyBuffer(capacity, k, 11), BruteForceBuffer(capacity, k, 11)
    for t, x in enumerate(stream):
        assert fast.add(x) == reference.add(x), t
        if t % 97 == 0 or t == n - 1:
            np.testing.assert_array_equal(fast.experiences, reference.experiences)
            np.testing.assert_array_equal(fast.scores, reference.scores())


@pytest.mark.slow
def test_full_size_matches_brute_force_on_5000_inputs():
    """The agent's sizes (capacity 500, k 20), dim 11, a random stream of 5,000 inputs: same
    contents and scores after every 250 inputs (the reference recomputes all scores every
    step)."""
    rng = np.random.default_rng(4)
    stream = _stream(rng, 5000, 11)
    defaults = RaahnConfig()
    assert (defaults.buffer_capacity, defaults.novelty_neighbours) == (500, 20)
    fast = NoveltyBuffer(defaults.buffer_capacity, defaults.novelty_neighbours, 11)
    reference = BruteForceBuffer(500, 20, 11)
    decisions = []
    for t, x in enumerate(stream):
        decision = fast.add(x)
        assert decision == reference.add(x), t
        decisions.append(decision)
        if t % 250 == 249:
            np.testing.assert_array_equal(fast.experiences, reference.experiences)
            np.testing.assert_array_equal(fast.scores, reference.scores())
    assert 0 < sum(decisions[500:]) < 4500  # both replacements and rejections happened


def test_fewer_than_k_others_and_empty():
    buf = NoveltyBuffer(capacity=10, k=20, dim=2)
    assert buf.add(np.array([0.0, 0.0]))
    np.testing.assert_array_equal(buf.scores, [0.0])  # no others: score 0
    buf.add(np.array([3.0, 4.0]))
    buf.add(np.array([0.0, 1.0]))
    # sum of distances to all (fewer than k) others
    np.testing.assert_allclose(buf.scores, [5.0 + 1.0, 5.0 + np.sqrt(18.0), 1.0 + np.sqrt(18.0)])


def test_tie_rules():
    """Equal to the least novel score: rejected; several least novel: lowest slot replaced."""
    buf = NoveltyBuffer(capacity=3, k=1, dim=1)
    for v in (0.0, 0.0, 5.0):
        buf.add(np.array([v]))
    np.testing.assert_array_equal(buf.scores, [0.0, 0.0, 5.0])
    assert not buf.add(np.array([0.0]))  # score 0, not > 0
    assert buf.add(np.array([2.0]))  # score 2 > 0: replaces slot 0 (first least novel)
    np.testing.assert_array_equal(buf.experiences[:, 0], [2.0, 0.0, 5.0])
    np.testing.assert_array_equal(buf.scores, [2.0, 2.0, 3.0])


def test_batched_buffers_are_independent():
    rng = np.random.default_rng(1)
    streams = _stream(rng, 3 * 300, 11).reshape(3, 300, 11)
    batch = BatchNoveltyBuffer(3, capacity=40, k=5, dim=11)
    singles = [NoveltyBuffer(40, 5, 11) for _ in range(3)]
    active = np.array([True, False, True])
    for t in range(300):
        inserted = batch.add(streams[:, t], active if t % 2 else None)
        for b in range(3):
            if t % 2 == 0 or active[b]:
                assert inserted[b] == singles[b].add(streams[b, t])
            else:
                assert not inserted[b]
    for b in range(3):
        n = batch.fill[b]
        np.testing.assert_array_equal(batch.experiences[b, :n], singles[b].experiences)
        np.testing.assert_array_equal(batch.scores[b, :n], singles[b].scores)
