"""LQR baseline for the pendulum envs: what a classical controller reaches with bang-bang force.

The gains come from the linearised model of the env (``DoublePendulumDynamics.linear_model``)
discretised with the env's control interval (zero-order hold, matrix exponential by
scaling and squaring) and the discrete algebraic Riccati equation solved by fixed-point
iteration in numpy (scipy is not a dependency). The env only accepts +-F, so the output is
bang-bang: push towards +x (action 1) when the LQR force -K s is positive.

The controller does not learn (``learns: never``): :class:`LQRLearner` is the agent ``lqr``
on any env that declares a linearised model (``EnvDeclaration.linear_model``: the double pendulum,
and cart-pole, where it is a ceiling for the learners: ``agent=lqr_cartpole``, a 4-entry
``q``); ``angle_sweep`` and ``cartpole_solve`` evaluate it only.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hebbrun.agents.base import Learner, register_agent
from hebbrun.core.config import ConfigError, bounded, typed
from hebbrun.core.declarations import UNMODULATED, EnvDeclaration, LearnerDeclaration
from hebbrun.core.rng import BatchRNG
from hebbrun.modulation.base import Modulation


@dataclass
class LQRConfig:
    """Schema of ``conf/agent/lqr.yaml``.

    Attributes:
        q: diagonal of the state cost (x, x', theta, theta', phi, phi').
        r: force cost.
        max_iterations, tolerance: of the Riccati fixed-point iteration.
    """

    name: str = "lqr"
    #: state cost diagonal (x, x', theta, theta', phi, phi')
    q: list[float] = field(default_factory=lambda: [1.0, 1.0, 100.0, 1.0, 100.0, 1.0])
    #: force cost (1.0 balanced best of 0.01..100 with bang-bang)
    r: float = bounded(1.0, above=0.0)
    max_iterations: int = bounded(100_000, min=1)
    tolerance: float = bounded(1e-10, above=0.0)


def expm(matrix: np.ndarray, terms: int = 24) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a Taylor series."""
    norm = np.linalg.norm(matrix, 1)
    squarings = max(0, int(np.ceil(np.log2(norm / 0.5))) if norm > 0.5 else 0)
    scaled = matrix / 2.0**squarings
    result = np.eye(matrix.shape[0])
    term = np.eye(matrix.shape[0])
    for k in range(1, terms + 1):
        term = term @ scaled / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def discretise(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (Ad, Bd) of s' = A s + B u over ``dt``."""
    n = a.shape[0]
    b = b.reshape(n, -1)
    augmented = np.zeros((n + b.shape[1], n + b.shape[1]))
    augmented[:n, :n] = a
    augmented[:n, n:] = b
    exp = expm(augmented * dt)
    return exp[:n, :n], exp[:n, n:]


#: the schema's defaults, the one source of the iteration limits below
_DEFAULTS = LQRConfig()


def solve_dare(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray,
               max_iterations: int = _DEFAULTS.max_iterations,
               tolerance: float = _DEFAULTS.tolerance) -> np.ndarray:
    """P of the discrete algebraic Riccati equation by fixed-point (value) iteration.

    P = Q + A'PA - A'PB (R + B'PB)^-1 B'PA, iterated from P = Q until the relative change
    is below ``tolerance``.

    Raises:
        RuntimeError: no convergence within ``max_iterations`` (not stabilisable?).
    """
    p = q.copy()
    for _ in range(max_iterations):
        bp = b.T @ p
        gain = np.linalg.solve(r + bp @ b, bp @ a)
        p_next = q + a.T @ p @ a - a.T @ p @ b @ gain
        p_next = 0.5 * (p_next + p_next.T)
        if np.max(np.abs(p_next - p)) <= tolerance * max(1.0, np.max(np.abs(p_next))):
            return p_next
        p = p_next
    raise RuntimeError(f"Riccati iteration did not converge in {max_iterations} iterations")


def lqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray, dt: float,
             max_iterations: int = _DEFAULTS.max_iterations,
             tolerance: float = _DEFAULTS.tolerance) -> np.ndarray:
    """Discrete LQR gain K (u = -K s) of the continuous model (A, B) sampled every ``dt``."""
    ad, bd = discretise(a, b, dt)
    p = solve_dare(ad, bd, q, r, max_iterations, tolerance)
    return np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)


class LQRController:
    """Bang-bang LQR policy for a pendulum env.

    Args:
        a, b: continuous linearised model s' = A s + B F.
        dt: control interval of the env (s).
        cfg: an :class:`LQRConfig` (its defaults when None).
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, dt: float,
                 cfg: LQRConfig | None = None) -> None:
        cfg = cfg or LQRConfig()
        q = np.diag(np.asarray(cfg.q, dtype=np.float64))
        if q.shape != a.shape:
            raise ValueError(f"agent.q: needs {a.shape[0]} entries (one per state), "
                             f"got {q.shape[0]}")
        r = np.array([[cfg.r]], dtype=np.float64)
        self.gain = lqr_gain(a, b, q, r, dt, cfg.max_iterations, cfg.tolerance)
        self.closed_loop = discretise(a, b, dt)
        ad, bd = self.closed_loop
        self.closed_loop_eigenvalues = np.linalg.eigvals(ad - bd @ self.gain)

    @classmethod
    def for_env(cls, env, cfg: LQRConfig | None = None) -> "LQRController":
        """Controller for a :class:`~hebbrun.envs.double_pendulum.DoublePendulumCartEnv`."""
        unwrapped = env.unwrapped if hasattr(env, "unwrapped") else env
        a, b = unwrapped.model.linear_model()
        return cls(a, b, unwrapped.tau, cfg)

    def force(self, observations: np.ndarray) -> np.ndarray:
        """The (unbounded) LQR force -K s of each observation (shape (..., 6) -> (...))."""
        return -(np.asarray(observations, dtype=np.float64) @ self.gain[0])

    def act(self, observations: np.ndarray) -> np.ndarray:
        """Bang-bang actions: 1 (+F) where the LQR force is positive, else 0 (-F)."""
        return (self.force(observations) > 0).astype(np.int64)


@register_agent
class LQRLearner(Learner):
    """The bang-bang LQR controller as a (non-learning) agent: the gains of the env's
    linearised model, computed when the learner is built; one gain row per seed (the same
    for all, unless a saved one is loaded)."""

    name = "lqr"
    config_class = LQRConfig

    @classmethod
    def declaration(cls, cfg: Any, env: EnvDeclaration) -> LearnerDeclaration:
        return LearnerDeclaration(observation_dims=None, action="discrete", action_dims=(2,),
                           learns="never", modulations=(UNMODULATED,),
                           env_features=("linear_model",), role="pushes left or right")

    @classmethod
    def check(cls, cfg: Any, env: EnvDeclaration, where: str) -> None:
        if len(cfg.q) != env.observation_dim:
            raise ConfigError(f"{where}.q: needs {env.observation_dim} entries, one per state "
                              f"variable of env '{env.name}', got {len(cfg.q)}")

    def __init__(self, cfg: Any, modulation: Modulation, env: EnvDeclaration, batch_size: int,
                 rng: BatchRNG) -> None:
        self.batch_size = int(batch_size)
        self.diverged = np.zeros(self.batch_size, dtype=bool)
        a, b, dt = env.linear_model()
        self.config = typed("agent", cfg)
        self.controller = LQRController(a, b, dt, self.config)
        #: (B, 1, n) the gain K of each seed
        self.gains = np.repeat(self.controller.gain[None], self.batch_size, axis=0)

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Bang-bang actions of each seed's gain: 1 where -K_b s_b > 0."""
        force = -np.einsum("bi,bi->b", np.asarray(observation, dtype=np.float64),
                           self.gains[:, 0])
        return (force > 0).astype(np.int64)

    def policy(self, index: int, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        gain = self.gains[index, 0]
        return lambda obs: (-(np.asarray(obs, dtype=np.float64) @ gain) > 0).astype(np.int64)

    def state_dict(self) -> dict[str, np.ndarray]:
        return {"gain": self.gains.copy()}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        gain = np.asarray(state["gain"])
        if gain.shape != self.gains.shape:
            raise ValueError(f"state gain: shape {gain.shape}, expected {self.gains.shape}")
        np.copyto(self.gains, gain)
