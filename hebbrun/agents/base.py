"""The learner interface: how protocols drive a batched learner, and the agent registry.

A batched learner (B seeds, leading batch axis everywhere) is driven like this::

    actions = learner.act(observation, learning)   # (B, obs) -> (B, controls) or (B,) int
    ... env step ...
    learner.observe(feedback, learning)            # Feedback: signals before/after, reward
    row = learner.diagnostics()                    # per-seed (B,) arrays of the episode
    learner.end_episode(mask)                      # episodic learning, a new episode
    learner.reset_diagnostics(mask)

What a learner needs from an env is its :class:`~hebbrun.core.declarations.LearnerDeclaration`
(``Learner.declaration(cfg, env)``); pairings are checked and learners built by
:mod:`hebbrun.engine.assembly`. Adding an agent is one module (a :class:`Learner` subclass
decorated with :func:`register_agent`, which also registers its config schema) plus one YAML
file.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from hebbrun.core.config import ConfigError
from hebbrun.core.declarations import EnvDeclaration, Feedback, LearnerDeclaration, config_value
from hebbrun.core.registry import Registry
from hebbrun.core.saved_state import read_state_file, write_state


class Learner(ABC):
    """B seeds of one agent (see the module docstring for the calling sequence).

    Subclasses set ``name`` and ``config_class`` (registered by :func:`register_agent`),
    implement :meth:`spec` and the batched methods. Attributes every learner has:
    ``batch_size`` and ``diverged`` ((B,) bool, seeds whose state became non-finite; they
    stop learning and act neutrally).
    """

    #: registry name (``agent.name``)
    name: ClassVar[str] = ""
    #: dataclass schema of the agent's config node
    config_class: ClassVar[type | None] = None
    #: file suffix of :meth:`save` (one seed's state)
    artifact_suffix: ClassVar[str] = ".npz"
    #: declares :meth:`frozen_policy` (the protocols' frozen-policy evaluation refuses a
    #: learner without it, in one line, before the run)
    has_frozen_policy: ClassVar[bool] = False

    batch_size: int
    diverged: np.ndarray

    @classmethod
    @abstractmethod
    def declaration(cls, cfg: Any, env: EnvDeclaration) -> LearnerDeclaration | None:
        """The declaration of this agent on ``env`` (a learner with one action space may
        return it whatever the env: the check compares), or None if it has no form for the
        env's action space."""

    @classmethod  # noqa: B027 (an optional hook: accepts by default)
    def check(cls, cfg: Any, env: EnvDeclaration, where: str) -> None:
        """Raise ConfigError (``<where>.<key>: ...``) if an option does not fit ``env``
        (checked after the declaration matched)."""

    @classmethod
    def sample_shape(cls, cfg: Any, env: EnvDeclaration) -> tuple[int, int]:
        """(n_pre, n_post) of the samples a modulation may hold for this agent (the
        presynaptic and postsynaptic sizes of its modulated layer; (0, 0): none)."""
        return 0, 0

    @classmethod
    def planned_bytes(cls, cfg: Any, env: EnvDeclaration, batch_size: int) -> int:
        """Bytes this learner will allocate for ``batch_size`` seeds (the large arrays only:
        what grows with the batch), so the runner can split a batch that would not fit the
        machine's memory before allocating anything. 0: the learner does not say."""
        return 0

    @abstractmethod
    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Actions of the B seeds for observations (B, n). ``learning`` (B,) bool."""

    def observe(self, feedback: Feedback, learning: np.ndarray) -> None:  # noqa: B027
        """After the env step: real-time learning of the seeds with ``learning``."""

    def end_episode(self, mask: np.ndarray | None = None) -> None:  # noqa: B027
        """The masked seeds' episodes ended (all when None): learn from the episode
        (episodic modulation), drop pending samples and the per-episode modulation memory.
        Diagnostics are kept until :meth:`reset_diagnostics`."""

    def diagnostics(self) -> dict[str, np.ndarray | None]:
        """Per-seed (B,) diagnostics of the current episode (results/README.md columns)."""
        return {}

    def reset_diagnostics(self, mask: np.ndarray | None = None) -> None:  # noqa: B027
        """Zero the diagnostics accumulators of the masked seeds."""

    @abstractmethod
    def state_dict(self) -> dict[str, np.ndarray]:
        """The learned state, arrays with a leading batch axis (copies)."""

    @abstractmethod
    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict` (same keys and shapes), in place."""

    # --- one seed's state in a file (Hebbian agents: npz of the state_dict row) -------

    def dump(self, index: int) -> bytes:
        """Seed ``index``'s state as the bytes of a file :meth:`load` reads (an npz of its
        :meth:`state_dict` row here; what the runner stores in ``artifacts/``)."""
        return write_state({key: value[index] for key, value in self.state_dict().items()})

    def save(self, index: int, path: str | Path) -> Path:
        """Write seed ``index``'s state to ``path`` (``artifact_suffix``); returns the path."""
        path = Path(path).with_suffix(self.artifact_suffix)
        path.write_bytes(self.dump(index))
        return path

    def load(self, index: int, path: str | Path) -> None:
        """Load seed ``index``'s state from a file written by :meth:`save`.

        The file is untrusted data (:mod:`hebbrun.core.saved_state`): never unpickled, and
        its keys, shapes, dtypes and finiteness are checked against this learner's state
        before anything is copied.

        Raises:
            ConfigError: one line naming the file (damaged, not an npz, object arrays,
                other keys or shapes, NaN or inf).
        """
        state = self.state_dict()
        saved = read_state_file(path, {key: value[index] for key, value in state.items()})
        for key, value in saved.items():
            state[key][index] = value
        try:
            self.load_state_dict(state)
        except ValueError as err:  # a value the learner cannot hold (an index out of range)
            raise ConfigError(f"{path}: {err}") from None

    # --- optional capabilities (declared by LearnerDeclaration.learns) -------------------------

    def policy(self, index: int, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        """Seed ``index``'s current policy as a function of any number of observations
        (learning off). Learners with ``learns`` trainer or never provide it, and the online
        learners that protocols evaluate at checkpoints (the car structure, the sign net:
        their deterministic policy, without output noise)."""
        raise NotImplementedError(f"agent '{self.name}' is driven with act(); it has no "
                                  "standalone policy")

    def frozen_policy(self) -> Callable[[np.ndarray], np.ndarray]:
        """A snapshot of every seed's current policy, batched over the seeds: observations
        (B, n_obs), row b for seed b, -> the env's actions of seed b's policy (B, controls)
        (or (B,) int on a discrete env), as :meth:`act` returns them with learning and
        exploration noise off (PPO's and SAC's mean action, the Hebbian output without its
        output noise). Calling it never changes the learner (no weight, autoencoder,
        novelty-buffer or modulation update, no draw from its random streams), and later
        updates of the learner do not change it. A seed's actions depend only on its own
        row. Learners that provide it set :attr:`has_frozen_policy`."""
        raise NotImplementedError(f"agent '{self.name}' has no frozen policy")

    def train(self, index: int, make_env: Callable[[], Any], seed: int, total_steps: int,
              on_episode: Callable[[int, float, int], bool] | None = None,
              progress: Callable[..., Any] | None = None, desc: str = "",
              schedule_steps: int | None = None) -> None:
        """Train seed ``index`` in its own loop on ``make_env()`` envs (``learns: trainer``):
        at most ``total_steps`` env steps, ``on_episode(index, return, length)`` after every
        training episode (True stops training)."""
        raise NotImplementedError(f"agent '{self.name}' has no training loop of its own")

    def trained_steps(self, index: int) -> int:
        """Env steps seed ``index`` has trained on (``learns: trainer``)."""
        raise NotImplementedError(f"agent '{self.name}' has no training loop of its own")


AGENTS = Registry("agent", "agent", "has no learner (hebbrun.agents.register_agent)")


def register_agent(cls: type[Learner]) -> type[Learner]:
    """Class decorator: make a learner (and its config schema) available as ``cls.name``."""
    return AGENTS.register(cls)


def learner_class(agent_cfg: Any, where: str = "agent") -> type[Learner]:
    """The registered learner of a validated agent config.

    Raises:
        ConfigError: the agent has a config schema but no learner.
    """
    return AGENTS.lookup(str(config_value(agent_cfg, "name")), where)
