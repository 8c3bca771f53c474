"""Counter-based random streams, one per seed, for batched simulation.

Every (arm, repeat) owns a 64-bit key derived from the experiment's root seed through
``numpy.random.SeedSequence``. A draw is a pure function of (key, call counter, element
index), hashed with splitmix64. Consequences a researcher relies on:

- the numbers seed ``b`` sees do not depend on which other seeds share its batch, on the
  batch size or on the number of worker processes (a resumed run that re-runs only the
  missing repeats reproduces them bit for bit);
- draws are vectorised over the batch (no Python loop over B generators per tick).

Convention: every draw is made for the whole batch in lockstep (mask results instead of
skipping draws), so a seed's counter sequence is the same however the batch is composed.
The same hash is available to numba kernels as :func:`uniform01_scalar`.

One source per formula: :func:`splitmix64`, :func:`box_muller` and :func:`scaled_uniform`
are plain numpy functions, and their kernel forms (:func:`splitmix64_kernel`,
:func:`box_muller_kernel`, :func:`scaled_uniform_kernel`) are the same source compiled by
numba, so an array draw and a kernel draw cannot drift apart. (Each form keeps its own math
library: numpy's vectorised ``cos`` and ``log1p`` differ from libm's in the last bit for a
few per cent of inputs, so the two are not merged into one compiled function.)
"""

from __future__ import annotations

import numba
import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_STREAM = np.uint64(0xD1B54A32D192ED03)
_TO_UNIT = 1.0 / float(1 << 53)


def splitmix64(x: np.ndarray) -> np.ndarray:
    """splitmix64 finaliser (Steele, Lea and Flood 2014) on uint64 values, wrapping arithmetic
    (callers silence numpy's overflow warning)."""
    x = x + _GOLDEN
    x = (x ^ (x >> np.uint64(30))) * _MIX1
    x = (x ^ (x >> np.uint64(27))) * _MIX2
    return x ^ (x >> np.uint64(31))


def box_muller(u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    """Standard normal z = sqrt(-2 ln(1 - u1)) cos(2 pi u2) of two uniform [0, 1) draws
    (Box-Muller; 1 - u1 > 0, so the logarithm is finite)."""
    return np.sqrt(-2.0 * np.log1p(-u1)) * np.cos(2.0 * np.pi * u2)


def scaled_uniform(low, high, u):
    """U(low, high) of a uniform [0, 1) draw u: low + (high - low) u (arrays or scalars)."""
    return low + (high - low) * u


#: the same formulas compiled for numba kernels (scalars)
splitmix64_kernel = numba.njit(cache=True, inline="always")(splitmix64)
box_muller_kernel = numba.njit(cache=True, inline="always")(box_muller)
scaled_uniform_kernel = numba.njit(cache=True, inline="always")(scaled_uniform)


def keys_from_seeds(seeds: list[np.random.SeedSequence]) -> np.ndarray:
    """One uint64 key per seed sequence (its first generated state word)."""
    return np.array([s.generate_state(1, np.uint64)[0] for s in seeds], dtype=np.uint64)


class BatchRNG:
    """Independent uniform streams for a batch of B seeds.

    Args:
        keys: uint64 array of shape (B,), one key per seed (see :func:`keys_from_seeds`).
    """

    def __init__(self, keys: np.ndarray) -> None:
        self.keys = np.asarray(keys, dtype=np.uint64).copy()
        self.counter = np.uint64(0)

    @property
    def batch_size(self) -> int:
        return int(self.keys.shape[0])

    def _bits(self, shape: tuple[int, ...]) -> np.ndarray:
        n = int(np.prod(shape, dtype=np.int64))
        with np.errstate(over="ignore"):
            call = splitmix64(self.keys ^ (self.counter * _STREAM))  # (B,)
            index = np.arange(n, dtype=np.uint64)
            bits = splitmix64(call[:, None] + index[None, :] * _GOLDEN)
        self.counter += np.uint64(1)
        return bits.reshape((self.batch_size, *shape))

    def random(self, shape: tuple[int, ...] = ()) -> np.ndarray:
        """Uniform [0, 1) floats of shape (B, *shape)."""
        return (self._bits(tuple(shape)) >> np.uint64(11)).astype(np.float64) * _TO_UNIT

    def uniform(self, low: float, high: float, shape: tuple[int, ...] = ()) -> np.ndarray:
        """Uniform [low, high) floats of shape (B, *shape)."""
        return scaled_uniform(low, high, self.random(shape))

    def normal(self, shape: tuple[int, ...] = ()) -> np.ndarray:
        """Standard normal floats of shape (B, *shape) (Box-Muller on two uniform draws)."""
        u1 = self.random(shape)
        u2 = self.random(shape)
        return box_muller(u1, u2)

    def next_counters(self) -> tuple[np.ndarray, np.uint64]:
        """Keys and a fresh counter for a numba kernel that draws with uniform01_scalar."""
        counter = self.counter
        self.counter += np.uint64(1)
        return self.keys, counter


@numba.njit(cache=True)
def uniform01_scalar(key: np.uint64, counter: np.uint64, index: np.uint64) -> float:
    """The same stream as :meth:`BatchRNG.random` element ``index`` of call ``counter``."""
    call = splitmix64_kernel(key ^ (counter * _STREAM))
    bits = splitmix64_kernel(call + index * _GOLDEN)
    return float(bits >> np.uint64(11)) * _TO_UNIT
