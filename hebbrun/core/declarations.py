"""The shared vocabulary of envs, learners and modulations: what each declares, what a
learner observes, and the kinds every pairing check reads.

Three declarations meet in a pairing check (:mod:`hebbrun.engine.assembly`), which reads only
them, never component names:

- :class:`EnvDeclaration` -- what an env offers a learner: observation size, action space
  (continuous controls or discrete actions), extra per-tick signals (the car's speed,
  heading and feeler wall), static data (the track's walls), the particular rewards defined
  on it, whether the protocol passes the env's per-step reward, an eq. 5-3-style
  preprocessing, a linearised model, gymnasium factories (one env, a vector env of B
  copies), a batched tick simulation, and the capabilities protocols check
  (:data:`CAPABILITIES`: the start state can be set, the env's own per-step reward, episodes
  the env ends itself, a natively batched vector env, a tick simulation). Each env module
  registers its own with :func:`register_env_declaration` under its config name.
- :class:`LearnerDeclaration` -- what a learner needs on a given env
  (``Learner.declaration(cfg, env)``): the observation sizes it takes, its action space, how
  it learns (:data:`LEARNING_MODES`), the modulation kinds it accepts and the env features it
  requires.
- the modulation kinds (:data:`REAL_TIME`, :data:`EPISODIC`, :data:`UNMODULATED`):
  ``Modulation.kind`` says when a scheme produces its signal.

:class:`Signals` and :class:`Feedback` are what a protocol hands a learner every tick.
Nothing here imports a component; components import this module.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Protocol

import numpy as np

from hebbrun.core.config import ConfigError

ActionKind = Literal["continuous", "discrete"]
LearningMode = Literal["online", "trainer", "never"]

#: kinds of modulation (``Modulation.kind``; learners declare the kinds they accept)
REAL_TIME = "real_time"
EPISODIC = "episodic"
UNMODULATED = "unmodulated"


def config_value(cfg: Any, key: str, default: Any = None) -> Any:
    """``cfg[key]`` of a config node, a dict, a dataclass or a bare name string (the name)."""
    if isinstance(cfg, str):
        return cfg if key == "name" else default
    try:
        return cfg[key] if key in cfg else default
    except TypeError:
        return getattr(cfg, key, default)


# --------------------------------------------------------------------------- env side

#: capability: config keys (``EnvDeclaration.start_keys``) set the state every episode starts
#: from (angle_sweep's start pairs)
SETTABLE_START = "settable_start"
#: capability: the env's own reward of every step (a gymnasium reward; returns are its sums)
STEP_REWARD = "step_reward"
#: capability: the env ends its episodes itself (termination, truncation at ``horizon``)
EPISODIC = "episodic"
#: capability: ``make_vector_env`` steps all copies in one array operation (not a loop of
#: single envs), so learners with their own training loop use it as their training env
NATIVE_BATCH = "native_batch"
#: capability: ``make_sim`` builds a batched simulation a protocol drives tick by tick and
#: whose episodes the protocol ends (:class:`TickSim`; the car track)
TICK_SIM = "tick_sim"

CAPABILITIES = {
    SETTABLE_START: "a start state that can be set",
    STEP_REWARD: "a per-step reward of its own",
    EPISODIC: "episodes it ends itself",
    NATIVE_BATCH: "a natively batched vector env",
    TICK_SIM: "a batched tick simulation the protocol drives",
}


class TickSim(Protocol):
    """The narrow interface the car protocols read of a batched tick simulation
    (``EnvDeclaration.make_sim``; :class:`hebbrun.envs.car_track.CarTrackSim`).

    Per-car state arrays (leading axis B, updated in place by :meth:`step` and
    :meth:`reset`): ``activations`` (B, n) the observation, ``speed`` (B, 2), ``heading``
    (B,) degrees, ``feeler_wall`` (B,) int (-1: none), ``position`` (B, 2), ``tick`` (B,) int
    ticks of the episode, ``laps`` (B,), ``lap_angle`` (B,) signed accumulated degrees,
    ``crashes`` (B,) int, ``crashed`` (B,) bool (a crash this tick), ``blocked`` (B,) bool;
    and ``walls`` (W, 4), the static data.
    """

    activations: np.ndarray
    speed: np.ndarray
    heading: np.ndarray
    feeler_wall: np.ndarray
    position: np.ndarray
    tick: np.ndarray
    laps: np.ndarray
    lap_angle: np.ndarray
    crashes: np.ndarray
    crashed: np.ndarray
    blocked: np.ndarray

    @property
    def walls(self) -> np.ndarray: ...

    def step(self, actions: np.ndarray) -> None: ...

    def reset(self, mask: np.ndarray | None = None) -> None: ...



@dataclass(frozen=True)
class EnvDeclaration:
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
        capabilities: what protocols may rely on (:data:`CAPABILITIES`).
        make_vector_env: ``make_vector_env(num_envs, autoreset_mode=AutoresetMode.DISABLED,
            dtype=np.float32)`` builds a gymnasium ``VectorEnv`` of ``num_envs`` copies
            (seeded by its ``reset(seed=...)``; ``dtype`` of the observations: float32 as the
            single env, or float64, the exact state where the env has one), or None.
        make_sim: ``make_sim(batch_size, keys)`` builds a batched :class:`TickSim` (with
            per-seed keys for its noise), or None.
        start_keys: config keys that set the start state (capability ``settable_start``).
        variant_keys: config keys that make one variant of the env another (the track, the
            start pair): what an evaluation moves a saved agent to by default.
        label: short name of this variant for tables (the track, the start pair).
        horizon: the most steps of an episode (the env truncates there), or None.
        step_reward_range: (lowest, highest) reward of one step of the env's own reward
            (capability ``step_reward``), None on a side the env does not bound; with the
            horizon it bounds an episode's return (:meth:`return_range`).
        solve_threshold: the mean return over a window of episodes that counts as solving
            the env (cartpole_solve's default), or None.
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
    capabilities: frozenset[str] = frozenset()
    make_vector_env: Callable[..., Any] | None = None
    make_sim: Callable[[int, np.ndarray | None], TickSim] | None = None
    start_keys: tuple[str, ...] = ()
    variant_keys: tuple[str, ...] = ()
    label: str = ""
    horizon: int | None = None
    step_reward_range: tuple[float | None, float | None] = (None, None)
    solve_threshold: float | None = None
    data: Mapping[str, Any] = field(default_factory=dict)

    def with_data(self, **data: Any) -> EnvDeclaration:
        """This spec with the statics of a built env (e.g. ``walls=sim.track.walls``)."""
        missing = set(data) - set(self.statics)
        if missing:
            raise ValueError(f"env '{self.name}' declares no static {', '.join(sorted(missing))}")
        return replace(self, data={**self.data, **data})

    def require(self, capabilities: tuple[str, ...], protocol: str, where: str = "env",
                signals: tuple[str, ...] = (), statics: tuple[str, ...] = ()) -> None:
        """Raise ConfigError (one line, naming ``<where>.name``) unless this env declares
        every capability, signal and static a protocol needs."""
        missing = [CAPABILITIES.get(c, c) + f" ({c})" for c in capabilities
                   if c not in self.capabilities]
        missing += [f"the signal {s}" for s in signals if s not in self.signals]
        missing += [f"the static {s}" for s in statics if s not in self.statics]
        if missing:
            offers = ", ".join(sorted(self.capabilities)) or "no capabilities"
            raise ConfigError(f"{where}.name: protocol '{protocol}' needs an env with "
                              f"{'; '.join(missing)}; env '{self.name}' declares {offers}")

    def return_range(self) -> tuple[float | None, float | None]:
        """(lowest, highest) return of one episode: ``horizon`` x the highest step reward
        (cart-pole: 200 on CartPole-v0, 500 on v1), 0 below when no step reward is negative;
        None on a side the env does not bound (no declared reward range or no horizon)."""
        lowest, highest = self.step_reward_range
        low = (0.0 if lowest is not None and lowest >= 0 else
               None if lowest is None or self.horizon is None else float(lowest) * self.horizon)
        high = (None if highest is None or self.horizon is None or highest < 0
                else float(highest) * self.horizon)
        return (low, high)

    def describe_actions(self) -> str:
        if self.action == "continuous":
            return f"{self.action_dim} continuous control(s) (env.controls={self.action_dim})"
        return f"one discrete action of {self.action_dim}"


ENV_DECLARATIONS: dict[str, Callable[[Any], EnvDeclaration]] = {}


def register_env_declaration(name: str):
    """Decorator: ``fn(env_cfg) -> EnvDeclaration`` describes the envs whose config ``name``
    is ``name`` (each env module registers its own)."""

    def decorate(fn: Callable[[Any], EnvDeclaration]) -> Callable[[Any], EnvDeclaration]:
        ENV_DECLARATIONS[name] = fn
        return fn

    return decorate


def widest_return_range(envs: Any) -> tuple[float | None, float | None]:
    """The range that holds the return of an episode on each of ``envs`` (declarations):
    the lowest low and highest high, None on a side one of them does not bound."""
    ranges = [env.return_range() for env in envs]
    lows, highs = [r[0] for r in ranges], [r[1] for r in ranges]
    if not ranges:
        return (None, None)
    return (None if None in lows else min(lows), None if None in highs else max(highs))


def env_declaration(env_cfg: Any, where: str = "env") -> EnvDeclaration:
    """The :class:`EnvDeclaration` of a validated env config.

    Raises:
        ConfigError: no spec is registered for this env (no learner can drive it).
    """
    from hebbrun.core.registry import load_all

    load_all()  # every env module registers its own declaration
    name = str(config_value(env_cfg, "name"))
    if name not in ENV_DECLARATIONS:
        raise ConfigError(f"{where}.name: env '{name}' has no EnvDeclaration, so no learner "
                          f"can drive it (hebbrun.core.declarations.register_env_declaration)")
    return ENV_DECLARATIONS[name](env_cfg)


class Signals:
    """Per-tick arrays of B envs: ``observation`` (B, n) and the extras an env declares
    (``EnvDeclaration.signals``: the car's ``speed`` (B, 2), ``heading`` (B,),
    ``feeler_wall`` (B,)).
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
        reward: (B,) the env's reward of the step (``EnvDeclaration.episode_reward``), else None.
        done: (B,) bool, episodes that terminated or were truncated at this step, or None
            when the protocol decides episode ends itself (the car protocols).
    """

    before: Signals
    after: Signals
    reward: np.ndarray | None = None
    done: np.ndarray | None = None


# --------------------------------------------------------------------------- learner side


@dataclass(frozen=True)
class LearnerDeclaration:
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
        env_features: EnvDeclaration entries that must be set (not None, not false):
            ``preprocessing``, ``linear_model``, ``make_env``, ``episode_reward``.
        role: how messages name what it is ("steers with 2 outputs", ...).
        uses_reward: it reads ``Feedback.reward`` every step (protocols whose reward costs
            work compute it only then).
        trains_batched: with ``learns: trainer``, its loop trains all seeds of a batch at
            once (``train_batch``, the batched PPO) instead of one seed after the other
            (``Learner.train``).
    """

    observation_dims: tuple[int, ...] | None
    action: ActionKind
    action_dims: tuple[int, ...] | None
    learns: LearningMode
    modulations: tuple[str, ...]
    env_features: tuple[str, ...] = ()
    role: str = ""
    uses_reward: bool = False
    trains_batched: bool = False


LEARNING_MODES = {
    "online": "learns online (act/observe, driven step by step)",
    "trainer": "learns only in its own training loop on a gymnasium env",
    "never": "does not learn (a fixed controller)",
}
