"""The novelty buffer of novelty-RAAHN (MSc thesis, sec. 2-2-2, eq. 2-5), exact and incremental.

Semantics:

- ``capacity`` experiences (the agent's ``buffer_capacity``, 500); the **novelty score** of an
  experience in the buffer is the sum of its Euclidean distances to its k nearest *other*
  experiences in the buffer (``novelty_neighbours``, 20);
- while the buffer is not full every offered experience is inserted;
- when full, the offered experience's score *against the buffer* (its k nearest among all
  ``capacity`` stored experiences) is compared with the lowest stored score; it replaces
  that least novel experience iff its score is strictly higher.

Choices where the thesis is silent (documented here, tested):

- **Fewer than k others** (a buffer holding n <= k experiences): the score is the sum of
  the distances to all n - 1 others (an empty-buffer first experience scores 0).
- **Ties**: the least novel experience is the one with the lowest score; among equal
  scores the lowest slot index. An offered experience whose score equals the lowest
  stored score is rejected (strictly higher is required, as in net3.py ``>``).
- **Slots**: experiences fill slots 0, 1, ... in arrival order; a replacement takes the
  slot of the experience it removes, so ``experiences[i]`` and ``scores[i]`` line up.
- Distances are sqrt of the sequential sum of squared differences, and a score is the sum
  of the k smallest distances in ascending order (:func:`hebbrun.agents.rules.experience_distance`,
  :func:`hebbrun.agents.rules.novelty_score`): the same bits as a full recompute.
- Both sizes come from the agent's schema (:class:`hebbrun.agents.hebbian_network.RaahnConfig`), the
  one place their defaults are written; the buffers here take them as required arguments.

Incremental update (no full recompute per tick): each slot keeps a sorted list of its
nearest others (distances and slot indices), between k and 2k of them. An offer costs one
pass of ``capacity`` distances; an insertion removes the replaced experience from the
lists that hold it, adds the new one to every list it enters, and rebuilds (one pass of
distances) only a list that has fallen below k entries. The pairwise distance matrix is
not stored (it would be 2 MB per seed).

Two interfaces: :class:`NoveltyBuffer` (one stream, ``add(x) -> bool``) and
:class:`BatchNoveltyBuffer` (B independent buffers, numba ``prange`` over seeds), which the
agents use; :func:`sample_and_train` in :mod:`hebbrun.agents.autoencoder` reads it.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from hebbrun.agents.rules import experience_distance, novelty_score


@numba.njit(cache=True, inline="always")
def _insert_sorted(dists, index, count, size, d, j, may_grow):
    """Insert (d, j) into the ascending list (dists, index) holding ``count`` <= size entries.

    ``may_grow``: the list holds *every* candidate so far, so d may extend it; otherwise it
    holds only the ``count`` smallest and d is inserted only if smaller than its last entry
    (a full list then drops its last entry). A tie goes after the equal entries.
    Returns the new count.
    """
    if count == 0:
        if not may_grow:
            return 0
        dists[0] = d
        index[0] = j
        return 1
    if d < dists[count - 1]:
        if count < size:
            pos = count
            count += 1
        else:
            pos = size - 1
    elif may_grow and count < size:
        dists[count] = d
        index[count] = j
        return count + 1
    else:
        return count
    while pos > 0 and dists[pos - 1] > d:
        dists[pos] = dists[pos - 1]
        index[pos] = index[pos - 1]
        pos -= 1
    dists[pos] = d
    index[pos] = j
    return count


@numba.njit(cache=True, inline="always")
def _remove_index(dists, index, count, j):
    """Remove slot j from the list if present; returns the new count."""
    for t in range(count):
        if index[t] == j:
            for u in range(t + 1, count):
                dists[u - 1] = dists[u]
                index[u - 1] = index[u]
            return count - 1
    return count


@numba.njit(cache=True)
def _rebuild_neighbours(experiences, fill, i, knn_dist, knn_index, size):
    """Recompute slot i's ``size`` nearest others from scratch; returns the count."""
    count = 0
    for j in range(fill):
        if j != i:
            d = experience_distance(experiences[i], experiences[j])
            count = _insert_sorted(knn_dist[i], knn_index[i], count, size, d, j, True)
    return count


@numba.njit(cache=True)
def _offer_one(x, experiences, fill, knn_dist, knn_index, knn_count, scores, k,
               cand_dist, old_dist, tmp_dist, tmp_index):
    """Offer experience x to one buffer. Returns (inserted, new fill).

    Each slot keeps the ``count`` nearest others, k <= count <= size = knn_dist.shape[1]
    (or all others when there are fewer): a removed neighbour is just deleted from a list,
    and a list is rebuilt only when it falls below k entries without holding all others.
    """
    capacity = experiences.shape[0]
    size = knn_dist.shape[1]
    n = fill
    # The offered experience's distances to every stored one and its score against them.
    count = 0
    for j in range(n):
        d = experience_distance(x, experiences[j])
        cand_dist[j] = d
        count = _insert_sorted(tmp_dist, tmp_index, count, k, d, j, True)
    if n < capacity:
        slot = n
        n += 1
        replacing = False
    else:
        candidate_score = novelty_score(tmp_dist, count, k)
        slot = 0
        for j in range(1, n):
            if scores[j] < scores[slot]:
                slot = j
        if not candidate_score > scores[slot]:
            return False, n
        replacing = True
    if replacing:  # distances of the removed experience: which lists can hold it
        for i in range(n):
            old_dist[i] = experience_distance(experiences[slot], experiences[i])
    experiences[slot, :] = x
    # The new experience's own neighbours: every other slot (not the one it replaces).
    count = 0
    for j in range(n):
        if j != slot:
            count = _insert_sorted(knn_dist[slot], knn_index[slot], count, size, cand_dist[j],
                                   j, True)
    knn_count[slot] = count
    scores[slot] = novelty_score(knn_dist[slot], count, k)
    # Every other slot: drop the removed experience, offer the new one, rebuild if short.
    # Only lists the removed or the new experience can enter are touched: a list holding
    # the removed one has its distance <= its last entry (the same bits, whichever order
    # the distance was computed in).
    others_before = n - 2  # others of i, not counting the slot being (re)filled
    for i in range(n):
        if i == slot:
            continue
        c = knn_count[i]
        changed = False
        if replacing and c > 0 and old_dist[i] <= knn_dist[i, c - 1]:
            c_new = _remove_index(knn_dist[i], knn_index[i], c, slot)
            changed = c_new != c
            c = c_new
        complete = c == others_before
        if complete or (c > 0 and cand_dist[i] < knn_dist[i, c - 1]):
            c = _insert_sorted(knn_dist[i], knn_index[i], c, size, cand_dist[i], slot, complete)
            changed = True
        if c < k and c < n - 1:
            c = _rebuild_neighbours(experiences, n, i, knn_dist, knn_index, size)
            changed = True
        if changed:
            knn_count[i] = c
            scores[i] = novelty_score(knn_dist[i], c, k)
    return True, n


def _offer_batch_py(x, active, experiences, fill, knn_dist, knn_index, knn_count, scores, k,
                 inserted):
    n_batch, capacity, _ = experiences.shape
    for b in prange(n_batch):
        inserted[b] = False
        if not active[b]:
            continue
        cand_dist = np.empty(capacity)
        old_dist = np.empty(capacity)
        tmp_dist = np.empty(k)
        tmp_index = np.empty(k, dtype=np.int64)
        ok, n = _offer_one(x[b], experiences[b], fill[b], knn_dist[b], knn_index[b],
                           knn_count[b], scores[b], k, cand_dist, old_dist, tmp_dist, tmp_index)
        inserted[b] = ok
        fill[b] = n


# prange over seeds on both cores for large batches; serial below (thread wake-ups cost
# tens of microseconds per call, more than a small batch's work)
PARALLEL_MIN_BATCH = 16
_offer_batch_parallel = numba.njit(cache=True, parallel=True)(_offer_batch_py)
_offer_batch_serial = numba.njit(cache=True)(_offer_batch_py)


class BatchNoveltyBuffer:
    """B independent novelty buffers (one per seed), updated in one numba call.

    Attributes:
        experiences: (B, capacity, dim) stored experiences (rows >= fill[b] are unused).
        scores: (B, capacity) novelty scores (rows >= fill[b] unused).
        fill: (B,) number of stored experiences.
    """

    #: the arrays of its state (``HebbianNetwork.state_dict`` keys ``buffer_<name>``)
    STATE = ("experiences", "scores", "fill", "knn_dist", "knn_index", "knn_count")

    def __init__(self, batch_size: int, capacity: int, k: int, dim: int,
                 spare_neighbours: int | None = None):
        if capacity < 1 or k < 1 or dim < 1:
            raise ValueError("novelty buffer: capacity, k and dim must be >= 1")
        self.capacity, self.k, self.dim = capacity, k, dim
        # each slot keeps up to k + spare nearest others, so removals rarely force a rebuild
        size = self.k + (self.k if spare_neighbours is None else int(spare_neighbours))
        self.experiences = np.zeros((batch_size, capacity, dim))
        self.scores = np.zeros((batch_size, capacity))
        self.fill = np.zeros(batch_size, dtype=np.int64)
        self.knn_dist = np.zeros((batch_size, capacity, size))
        self.knn_index = np.zeros((batch_size, capacity, size), dtype=np.int64)
        self.knn_count = np.zeros((batch_size, capacity), dtype=np.int64)
        self._inserted = np.zeros(batch_size, dtype=np.bool_)

    @property
    def batch_size(self) -> int:
        return int(self.fill.shape[0])

    def index_limits(self) -> list[tuple[str, int]]:
        """(state array, highest allowed value) of the integer state the kernels index
        with: fill in 0 .. capacity, neighbour counts in 0 .. the list length, neighbour
        slots below capacity."""
        return [("fill", self.capacity), ("knn_count", self.knn_index.shape[2]),
                ("knn_index", self.capacity - 1)]

    def add(self, x: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        """Offer x[b] (shape (B, dim)) to buffer b for every active seed.

        Returns:
            (B,) bool, whether each experience was inserted (False for inactive seeds).
        """
        x = np.ascontiguousarray(x, dtype=np.float64)
        if x.shape != (self.batch_size, self.dim):
            raise ValueError(
                f"novelty buffer: expected ({self.batch_size}, {self.dim}), got {x.shape}")
        if active is None:
            active = np.ones(self.batch_size, dtype=np.bool_)
        kernel = (_offer_batch_parallel if self.batch_size >= PARALLEL_MIN_BATCH
                  else _offer_batch_serial)
        kernel(x, np.asarray(active, dtype=np.bool_), self.experiences, self.fill,
                     self.knn_dist, self.knn_index, self.knn_count, self.scores, self.k,
                     self._inserted)
        return self._inserted.copy()


class FifoBuffer:
    """B first-in-first-out experience buffers (``agent.buffer: fifo``, an ablation of the
    novelty buffer of eq. 2-5): every offered experience is stored; once ``capacity`` are
    held, each new one replaces the oldest. The autoencoder then trains on the most recent
    ``capacity`` experiences instead of the most novel ones (same interface as
    :class:`BatchNoveltyBuffer`: ``experiences``, ``fill``, ``add``).

    Slots fill 0, 1, ... in arrival order, then wrap round: ``next_slot[b]`` is where seed
    b's next experience goes, which is also its oldest stored one once the buffer is full
    (:meth:`ordered` gives the contents oldest first).
    """

    STATE = ("experiences", "fill", "next_slot")

    def __init__(self, batch_size: int, capacity: int, dim: int):
        if capacity < 1 or dim < 1:
            raise ValueError("FIFO buffer: capacity and dim must be >= 1")
        self.capacity, self.dim = capacity, dim
        self.experiences = np.zeros((batch_size, capacity, dim))
        self.fill = np.zeros(batch_size, dtype=np.int64)
        self.next_slot = np.zeros(batch_size, dtype=np.int64)

    @property
    def batch_size(self) -> int:
        return int(self.fill.shape[0])

    def index_limits(self) -> list[tuple[str, int]]:
        """See :meth:`BatchNoveltyBuffer.index_limits`."""
        return [("fill", self.capacity), ("next_slot", self.capacity - 1)]

    def add(self, x: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        """Store x[b] (shape (B, dim)) in buffer b for every active seed, replacing its
        oldest experience when full. Returns (B,) bool: stored (every active seed)."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.batch_size, self.dim):
            raise ValueError(
                f"FIFO buffer: expected ({self.batch_size}, {self.dim}), got {x.shape}")
        active = (np.ones(self.batch_size, dtype=bool) if active is None
                  else np.asarray(active, dtype=bool))
        rows = np.flatnonzero(active)
        slots = self.next_slot[rows]
        self.experiences[rows, slots] = x[rows]
        self.next_slot[rows] = (slots + 1) % self.capacity
        self.fill[rows] = np.minimum(self.fill[rows] + 1, self.capacity)
        return active.copy()

    def ordered(self, index: int) -> np.ndarray:
        """Seed ``index``'s stored experiences, oldest first, shape (fill, dim)."""
        n = int(self.fill[index])
        if n < self.capacity:
            return self.experiences[index, :n].copy()
        return np.roll(self.experiences[index], -int(self.next_slot[index]), axis=0)


class NoveltyBuffer:
    """One novelty buffer (single stream): ``NoveltyBuffer(capacity, k, dim)``.

    ``add(x) -> bool`` offers one experience; ``experiences`` (fill, dim) and ``scores``
    (fill,) are the current contents in slot order. See the module docstring for the exact
    semantics, tie-breaking and the fewer-than-k case.
    """

    def __init__(self, capacity: int, k: int, dim: int):
        self._batch = BatchNoveltyBuffer(1, capacity, k, dim)
        self._active = np.ones(1, dtype=np.bool_)

    @property
    def capacity(self) -> int:
        return self._batch.capacity

    def __len__(self) -> int:
        return int(self._batch.fill[0])

    def add(self, x: np.ndarray) -> bool:
        """Offer experience x (shape (dim,)); True if it was inserted."""
        return bool(self._batch.add(np.asarray(x, dtype=np.float64)[None, :], self._active)[0])

    @property
    def experiences(self) -> np.ndarray:
        return self._batch.experiences[0, : len(self)].copy()

    @property
    def scores(self) -> np.ndarray:
        return self._batch.scores[0, : len(self)].copy()
