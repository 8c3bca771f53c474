"""The modulation interface: one call shape for every modulation scheme, and its registry.

A learner receives a built :class:`Modulation` and calls, for all B seeds in lockstep:

- every tick, after the env step: ``m, pre, post, has = modulation.step(pre, post, feedback)``
  with the sample of this tick (presynaptic x_k (B, n_pre), postsynaptic u_k (B, n_post))
  and the :class:`~hebbrun.agents.base.Feedback` (signals at k and k+1, the env reward).
  It returns the sample to learn now and its modulation: m (B,), that sample's pre/post
  (the current one, or a delayed one: eq. 3-4) and ``has`` (B,) bool, seeds for which a
  sample is due (learn where ``has`` and learning);
- at episode ends: ``m = modulation.end_episode(mask, episode_return)``, the modulation of
  every recorded sample of the ended episodes (episodic schemes; 0 for the others);
- ``modulation.reset(mask)``: forget the per-episode memory of the masked seeds.

``kind`` says when a scheme produces its signal: :data:`REAL_TIME` (every tick:
wall_avoidance, global_reward), :data:`EPISODIC` (at episode ends: episodic) or
:data:`UNMODULATED` (never: m = 0, the scheme none).
Learners declare the kinds they accept; :meth:`Modulation.fits` and
:meth:`Modulation.check` say whether a scheme applies to an env (its signals, statics,
rewards), so pairings are checked before anything runs.

Adding a modulation is one module (a subclass decorated with :func:`register_modulation`,
which also registers its config schema) plus one YAML file.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from hebbrun.core.config import typed
from hebbrun.core.declarations import REAL_TIME, config_value
from hebbrun.core.registry import Registry

if TYPE_CHECKING:  # pragma: no cover
    from hebbrun.core.declarations import EnvDeclaration, Feedback

Credit = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class ModulationContext:
    """What a modulation is built with: B seeds, the env (with its ``data``, e.g. the walls)
    and the sample shape of the learner's modulated layer."""

    batch_size: int
    env: EnvDeclaration
    n_pre: int = 0
    n_post: int = 0


class Modulation(ABC):
    """Base class of the modulation schemes (see the module docstring).

    Built from the validated ``modulation`` node (or its schema instance): ``cfg`` is the
    scheme's schema dataclass (:func:`hebbrun.core.config.typed`), so every default and
    type is the schema's and no scheme re-reads or re-casts a config value.
    """

    #: registry name (``modulation.name``)
    name: ClassVar[str] = ""
    #: dataclass schema of the scheme's config node
    config_class: ClassVar[type | None] = None
    #: REAL_TIME | EPISODIC | UNMODULATED
    kind: ClassVar[str] = REAL_TIME
    #: Signals entries it reads (``EnvDeclaration.signals``)
    requires_signals: ClassVar[tuple[str, ...]] = ()
    #: static env data it is built with (``EnvDeclaration.statics``)
    requires_statics: ClassVar[tuple[str, ...]] = ()
    #: it needs the env's per-step reward (``EnvDeclaration.episode_reward``)
    requires_episode_reward: ClassVar[bool] = False

    def __init__(self, cfg: Any, context: ModulationContext) -> None:
        self.cfg = typed("modulation", cfg)
        self.batch_size = int(context.batch_size)
        B = self.batch_size
        self._zeros = np.zeros(B)
        self._everyone = np.ones(B, dtype=bool)
        self._no_one = np.zeros(B, dtype=bool)

    @classmethod
    def fits(cls, env: EnvDeclaration) -> bool:
        """Whether the env provides what this scheme reads."""
        return (set(cls.requires_signals) <= env.signals
                and set(cls.requires_statics) <= env.statics
                and (env.episode_reward or not cls.requires_episode_reward))

    @classmethod  # noqa: B027 (an optional hook: accepts by default)
    def check(cls, cfg: Any, env: EnvDeclaration, where: str) -> None:
        """Raise ConfigError (``<where>.<key>: ...``) if an option does not apply to ``env``."""

    @abstractmethod
    def step(self, pre: np.ndarray, post: np.ndarray, feedback: Feedback) -> Credit:
        """(m, pre, post, has) of the sample to learn after this tick (module docstring)."""

    def end_episode(self, mask: np.ndarray, episode_return: np.ndarray) -> np.ndarray:
        """m (B,) for every sample of the masked seeds' ended episodes (0 elsewhere); the
        episodic schemes override this, the others give no episode modulation."""
        return self._zeros

    def reset(self, mask: np.ndarray | None = None) -> None:  # noqa: B027
        """Forget the per-episode memory of the masked seeds (all when None)."""


MODULATIONS = Registry("modulation", "modulation",
                       "has no implementation (hebbrun.modulation.register_modulation)")


def register_modulation(cls: type[Modulation]) -> type[Modulation]:
    """Class decorator: make a modulation scheme (and its schema) available as ``cls.name``."""
    return MODULATIONS.register(cls)


def modulation_class(cfg: Any, where: str = "modulation") -> type[Modulation]:
    """The registered scheme of a validated modulation config (a node, its schema instance
    or the bare name).

    Raises:
        ConfigError: the modulation has a config schema but no implementation.
    """
    return MODULATIONS.lookup(config_value(cfg, "name"), where)


def usable_modulations(kinds: Iterable[str], env: EnvDeclaration) -> list[str]:
    """Names of the registered schemes of the given kinds that apply to ``env``."""
    kinds = tuple(kinds)
    return [name for name, cls in MODULATIONS.items() if cls.kind in kinds and cls.fits(env)]


def build_modulation(cfg: Any, context: ModulationContext) -> Modulation:
    """The built scheme of a validated modulation config."""
    return modulation_class(cfg)(cfg, context)
