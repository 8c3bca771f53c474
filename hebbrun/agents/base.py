"""The learner interface: what an env offers, what a learner needs, and how protocols drive it.

Three declarations meet here, and the pairing check reads only them (no component names):

- :class:`EnvSpec` -- what an env offers a learner: observation size, action space
  (continuous controls or discrete actions), extra per-tick signals (the car's speed,
  heading and feeler wall), static data (the track's walls), the particular rewards defined
  on it, whether the protocol passes the env's per-step reward, an eq. 5-3-style
  preprocessing, a linearised model, a gymnasium factory. Registered per env config name
  with :func:`register_env_spec` (built-in envs: :mod:`hebbrun.agents.env_specs`).
- :class:`LearnerSpec` -- what a learner needs on a given env (``Learner.spec(cfg, env)``):
  the observation sizes it takes, its action space, how it learns (``online``: inside
  act/observe/reset as a protocol drives it step by step; ``trainer``: in its own loop on a
  gymnasium env, :meth:`Learner.train`; ``never``: a fixed controller), the modulation
  kinds it accepts and the env features it requires.
- ``Modulation.kind`` / ``Modulation.check`` (:mod:`hebbrun.modulation.base`).

A batched learner (B seeds, leading batch axis everywhere) is driven like this::

    actions = learner.act(observation, learning)   # (B, obs) -> (B, controls) or (B,) int
    ... env step ...
    learner.observe(feedback, learning)            # Feedback: signals before/after, reward
    row = learner.diagnostics()                    # per-seed (B,) arrays of the episode
    learner.reset(mask)                            # episode ends: episodic learning, new episode
    learner.reset_diagnostics(mask)

Adding an agent is one module (a :class:`Learner` subclass decorated with
:func:`register_agent`, which also registers its config schema) plus one YAML file.
"""

from __future__ import annotations

import io
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np

from hebbrun.config import ConfigError, Registry
from hebbrun.rng import BatchRNG

ActionKind = Literal["continuous", "discrete"]
LearningMode = Literal["online", "trainer", "never"]


# --------------------------------------------------------------------------- env side


@dataclass(frozen=True)
class EnvSpec:
    """What an env offers a learner (built from the env config; ``data`` once it exists).

    Attributes:
        name: the env's config name (for messages).
        observation_dim: size of the observation a learner acts on.
        action: ``continuous`` (``action_dim`` controls in [0, 1]) or ``discrete``
            (``action_dim`` actions, an int per seed).
        action_dim: number of controls or of discrete actions.
        signals: per-tick arrays a :class:`Signals` carries besides ``observation``.
        statics: names of static env data given to components when they are built (``data``).
        rewards: particular rewards defined on this env (:mod:`hebbrun.modulation.rewards`);
            the first is the one ``reward: auto`` picks.
        episode_reward: the protocol passes a per-step reward in ``Feedback.reward`` (the
            env's; on the car track the protocol's own, :mod:`hebbrun.protocols.car_session`),
            so an episode's return exists (episodic modulation, PPO learning online).
        preprocessing: (scale, offset) of the eq. 5-3-style affine map of the observation the
            car structure uses on this env, or None.
        linear_model: returns (A, B, dt) of the linearised dynamics s' = A s + B F sampled
            every dt (for LQR), or None.
        make_env: builds one gymnasium env of this config (for learners with their own
            training loop), or None.
        action_bounds: (low, high) of every continuous control the env accepts (actions
            outside are clipped by the env), or None.
        data: the statics of a built env (``{"walls": (W, 4) array}``); empty at check time.
    """

    name: str
    observation_dim: int
    action: ActionKind
    action_dim: int
    signals: frozenset[str] = frozenset()
    statics: frozenset[str] = frozenset()
    rewards: tuple[str, ...] = ()
    episode_reward: bool = False
    preprocessing: tuple[np.ndarray, np.ndarray] | None = None
    linear_model: Callable[[], tuple[np.ndarray, np.ndarray, float]] | None = None
    make_env: Callable[[], Any] | None = None
    action_bounds: tuple[float, float] | None = None
    data: Mapping[str, Any] = field(default_factory=dict)

    def with_data(self, **data: Any) -> EnvSpec:
        """This spec with the statics of a built env (e.g. ``walls=sim.track.walls``)."""
        missing = set(data) - set(self.statics)
        if missing:
            raise ValueError(f"env '{self.name}' declares no static {', '.join(sorted(missing))}")
        return replace(self, data={**self.data, **data})

    def describe_actions(self) -> str:
        if self.action == "continuous":
            return f"{self.action_dim} continuous control(s) (env.controls={self.action_dim})"
        return f"one discrete action of {self.action_dim}"


ENV_SPECS: dict[str, Callable[[Any], EnvSpec]] = {}


def register_env_spec(name: str):
    """Decorator: ``fn(env_cfg) -> EnvSpec`` describes envs whose config ``name`` is ``name``."""

    def decorate(fn: Callable[[Any], EnvSpec]) -> Callable[[Any], EnvSpec]:
        ENV_SPECS[name] = fn
        return fn

    return decorate


def env_spec(env_cfg: Any, where: str = "env") -> EnvSpec:
    """The :class:`EnvSpec` of a validated env config.

    Raises:
        ConfigError: no spec is registered for this env (no learner can drive it).
    """
    import hebbrun.agents.env_specs  # noqa: F401  (registers the built-in envs)

    name = str(_get(env_cfg, "name"))
    if name not in ENV_SPECS:
        raise ConfigError(f"{where}.name: env '{name}' declares no EnvSpec, so no learner can "
                          f"drive it (hebbrun.agents.register_env_spec)")
    return ENV_SPECS[name](env_cfg)


class Signals:
    """Per-tick arrays of B envs: ``observation`` (B, n) and the extras an env declares
    (``EnvSpec.signals``: the car's ``speed`` (B, 2), ``heading`` (B,), ``feeler_wall`` (B,)).
    Attributes are reassigned, not reallocated, each tick by the protocol's env adapter."""

    def __init__(self, observation: np.ndarray | None = None, **extras: np.ndarray) -> None:
        self.observation = observation
        for key, value in extras.items():
            setattr(self, key, value)


@dataclass
class Feedback:
    """What a learner observes after an env step (one object reused every tick).

    Attributes:
        before: the signals at tick k, when the learner acted (``before.observation`` is what
            ``act`` received).
        after: the signals at tick k+1, after the env step.
        reward: (B,) the env's reward of the step (``EnvSpec.episode_reward``), else None.
        done: (B,) bool, episodes that terminated or were truncated at this step, or None
            when the protocol decides episode ends itself (the car protocols).
    """

    before: Signals
    after: Signals
    reward: np.ndarray | None = None
    done: np.ndarray | None = None


# --------------------------------------------------------------------------- learner side


@dataclass(frozen=True)
class LearnerSpec:
    """What a learner needs on one env (its declaration, read by the pairing checks).

    Attributes:
        observation_dims: observation sizes it takes (None: any).
        action: the action space it produces.
        action_dims: controls / action counts it can drive (None: any).
        learns: ``online`` (inside act/observe/reset, driven step by step by a protocol),
            ``trainer`` (its own loop on a gymnasium env: :meth:`Learner.train`) or
            ``never`` (a fixed controller).
        modulations: modulation kinds it accepts (``Modulation.kind``: REAL_TIME, EPISODIC,
            UNMODULATED of :mod:`hebbrun.modulation.base`).
        env_features: EnvSpec entries that must be set (not None, not false):
            ``preprocessing``, ``linear_model``, ``make_env``, ``episode_reward``.
        role: how messages name what it is ("steers with 2 outputs", ...).
        uses_reward: it reads ``Feedback.reward`` every step (protocols whose reward costs
            work compute it only then).
    """

    observation_dims: tuple[int, ...] | None
    action: ActionKind
    action_dims: tuple[int, ...] | None
    learns: LearningMode
    modulations: tuple[str, ...]
    env_features: tuple[str, ...] = ()
    role: str = ""
    uses_reward: bool = False


LEARNING_MODES = {
    "online": "learns online (act/observe, driven step by step)",
    "trainer": "learns only in its own training loop on a gymnasium env",
    "never": "does not learn (a fixed controller)",
}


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

    batch_size: int
    diverged: np.ndarray

    @classmethod
    @abstractmethod
    def spec(cls, cfg: Any, env: EnvSpec) -> LearnerSpec | None:
        """The declaration of this agent on ``env`` (a learner with one action space may
        return it whatever the env: the check compares), or None if it has no form for the
        env's action space."""

    @classmethod  # noqa: B027 (an optional hook: accepts by default)
    def check(cls, cfg: Any, env: EnvSpec, where: str) -> None:
        """Raise ConfigError (``<where>.<key>: ...``) if an option does not fit ``env``
        (checked after the declaration matched)."""

    @classmethod
    def sample_shape(cls, cfg: Any, env: EnvSpec) -> tuple[int, int]:
        """(n_pre, n_post) of the samples a modulation may hold for this agent (the
        presynaptic and postsynaptic sizes of its modulated layer; (0, 0): none)."""
        return 0, 0

    @abstractmethod
    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Actions of the B seeds for observations (B, n). ``learning`` (B,) bool."""

    def observe(self, feedback: Feedback, learning: np.ndarray) -> None:  # noqa: B027
        """After the env step: real-time learning of the seeds with ``learning``."""

    def reset(self, mask: np.ndarray | None = None) -> None:  # noqa: B027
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
        buffer = io.BytesIO()
        np.savez(buffer, **{key: value[index] for key, value in self.state_dict().items()})
        return buffer.getvalue()

    def save(self, index: int, path: str | Path) -> Path:
        """Write seed ``index``'s state to ``path`` (``artifact_suffix``); returns the path."""
        path = Path(path).with_suffix(self.artifact_suffix)
        path.write_bytes(self.dump(index))
        return path

    def load(self, index: int, path: str | Path) -> None:
        """Load seed ``index``'s state from a file written by :meth:`save`."""
        state = self.state_dict()
        with np.load(Path(path)) as saved:
            missing = sorted(set(state) - set(saved.files))
            if missing:
                raise ValueError(f"{path}: no {', '.join(missing)} in the saved agent")
            for key in state:
                if saved[key].shape != state[key].shape[1:]:
                    raise ValueError(f"{path}: {key} has shape {saved[key].shape}, this agent "
                                     f"needs {state[key].shape[1:]}")
                state[key][index] = saved[key]
        self.load_state_dict(state)

    # --- optional capabilities (declared by LearnerSpec.learns) -------------------------

    def policy(self, index: int, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        """Seed ``index``'s current policy as a function of any number of observations
        (learning off). Learners with ``learns`` trainer or never provide it, and the online
        learners that protocols evaluate at checkpoints (the car structure, the sign net:
        their deterministic policy, without output noise)."""
        raise NotImplementedError(f"agent '{self.name}' is driven with act(); it has no "
                                  "standalone policy")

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
    return AGENTS.lookup(str(_get(agent_cfg, "name")), where)


# --------------------------------------------------------------------------- pairing


def _get(cfg: Any, key: str, default: Any = None) -> Any:
    if isinstance(cfg, str):
        return cfg if key == "name" else default
    try:
        return cfg[key] if key in cfg else default
    except TypeError:
        return getattr(cfg, key, default)


def _dims(values: Iterable[int]) -> str:
    return " or ".join(str(v) for v in values)


def check_learner(agent_cfg: Any, env: EnvSpec, learns: Iterable[str] | None = None,
                  protocol: str = "", where: str = "") -> LearnerSpec:
    """The learner's declaration on ``env``; ConfigError (one line) if it cannot run there.

    Args:
        agent_cfg: validated agent config.
        env: the env's spec.
        learns: learning modes the protocol can drive (None: any).
        protocol: the protocol's name (for messages).
        where: message prefix (``"arms.raahn."``).
    """
    cls = learner_class(agent_cfg, f"{where}agent")
    name = cls.name
    spec = cls.spec(agent_cfg, env)
    offers = "continuous controls" if env.action == "discrete" else "discrete actions"
    action_problem = (f"{where}agent.name: agent '{name}' produces {offers}; env "
                      f"'{env.name}' takes {env.describe_actions()}")
    if spec is None:
        raise ConfigError(action_problem)
    if spec.observation_dims is not None and env.observation_dim not in spec.observation_dims:
        raise ConfigError(f"{where}agent.name: agent '{name}' needs a "
                          f"{_dims(spec.observation_dims)}-dimensional observation; env "
                          f"'{env.name}' gives {env.observation_dim}")
    if spec.action != env.action:
        raise ConfigError(action_problem)
    if spec.action_dims is not None and env.action_dim not in spec.action_dims:
        if env.action == "continuous":
            raise ConfigError(f"{where}agent.name: agent '{name}' {spec.role or 'drives'} and "
                              f"needs env.controls={_dims(spec.action_dims)}; env '{env.name}' "
                              f"has controls={env.action_dim}")
        raise ConfigError(f"{where}agent.name: agent '{name}' {spec.role or 'chooses'} among "
                          f"{_dims(spec.action_dims)} actions; env '{env.name}' has "
                          f"{env.action_dim}")
    if learns is not None and spec.learns not in tuple(learns):
        raise ConfigError(f"{where}agent.name: agent '{name}' {LEARNING_MODES[spec.learns]} "
                          f"(learns: {spec.learns}); protocol '{protocol}' drives agents with "
                          f"learns: {', '.join(learns)}")
    for feature in spec.env_features:
        if getattr(env, feature) is None or getattr(env, feature) is False:
            raise ConfigError(f"{where}agent.name: agent '{name}' needs the env's {feature} "
                              f"(EnvSpec.{feature}); env '{env.name}' declares none")
    cls.check(agent_cfg, env, f"{where}agent")
    return spec


def check_pairing(agent_cfg: Any, modulation_cfg: Any, env: EnvSpec,
                  learns: Iterable[str] | None = None, protocol: str = "",
                  where: str = "") -> LearnerSpec:
    """:func:`check_learner` and the modulation: its kind must be one the learner accepts
    and it must apply to the env (``Modulation.check``). Returns the learner's spec."""
    from hebbrun.modulation.base import modulation_class, usable_modulations

    spec = check_learner(agent_cfg, env, learns, protocol, where)
    cls = modulation_class(modulation_cfg, f"{where}modulation")
    if cls.kind not in spec.modulations or not cls.fits(env):
        usable = usable_modulations(spec.modulations, env)
        raise ConfigError(
            f"{where}modulation.name: '{cls.name}' does not work with agent "
            f"'{_get(agent_cfg, 'name')}' on env '{env.name}' (use {', '.join(usable)})")
    cls.check(modulation_cfg, env, f"{where}modulation")
    return spec


def build_learner(agent_cfg: Any, modulation_cfg: Any, env: EnvSpec, batch_size: int,
                  rng: BatchRNG) -> Learner:
    """The batched learner of a validated (agent, modulation) pair on ``env`` (with its
    ``data``), its modulation built first and handed to it.

    Raises:
        ConfigError: the pairing does not fit (see :func:`check_pairing`).
    """
    from hebbrun.modulation.base import ModulationContext, build_modulation

    check_pairing(agent_cfg, modulation_cfg, env)
    cls = learner_class(agent_cfg)
    n_pre, n_post = cls.sample_shape(agent_cfg, env)
    modulation = build_modulation(modulation_cfg, ModulationContext(int(batch_size), env, n_pre,
                                                                    n_post))
    return cls(agent_cfg, modulation, env, int(batch_size), rng)
