"""Pairing and building: does an (agent, modulation) pair fit an env, and its learner.

Reads only the declarations (:mod:`hebbrun.core.declarations`): the env's, the learner's
(``Learner.declaration``) and the modulation's kind and requirements. Every message is one
line naming the config key to change.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from typing import Any

from hebbrun.agents.base import Learner, learner_class
from hebbrun.core.config import ConfigError
from hebbrun.core.declarations import (
    LEARNING_MODES,
    UNMODULATED,
    EnvDeclaration,
    LearnerDeclaration,
    config_value,
)
from hebbrun.core.rng import BatchRNG
from hebbrun.modulation.base import (
    MODULATIONS,
    ModulationContext,
    build_modulation,
    modulation_class,
    usable_modulations,
)


def _dims(values: Iterable[int]) -> str:
    return " or ".join(str(v) for v in values)


def check_learner(agent_cfg: Any, env: EnvDeclaration, learns: Iterable[str] | None = None,
                  protocol: str = "", where: str = "") -> LearnerDeclaration:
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
    spec = cls.declaration(agent_cfg, env)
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
                              f"(EnvDeclaration.{feature}); env '{env.name}' declares none")
    cls.check(agent_cfg, env, f"{where}agent")
    return spec


def check_pairing(agent_cfg: Any, modulation_cfg: Any, env: EnvDeclaration,
                  learns: Iterable[str] | None = None, protocol: str = "",
                  where: str = "") -> LearnerDeclaration:
    """:func:`check_learner` and the modulation: its kind must be one the learner accepts
    and it must apply to the env (``Modulation.check``). Returns the learner's spec."""
    spec = check_learner(agent_cfg, env, learns, protocol, where)
    if takes_no_modulation(spec):
        # built with the unmodulated scheme, whatever the modulation group says
        named = config_value(modulation_cfg, "name")
        if modulation_class(modulation_cfg, f"{where}modulation").kind != UNMODULATED:
            logging.getLogger(__name__).info(
                "%smodulation: agent '%s' takes no modulation; '%s' is not used", where,
                config_value(agent_cfg, "name"), named)
        return spec
    cls = modulation_class(modulation_cfg, f"{where}modulation")
    if cls.kind not in spec.modulations or not cls.fits(env):
        usable = usable_modulations(spec.modulations, env)
        raise ConfigError(
            f"{where}modulation.name: '{cls.name}' does not work with agent "
            f"'{config_value(agent_cfg, 'name')}' on env '{env.name}' (use {', '.join(usable)})")
    cls.check(modulation_cfg, env, f"{where}modulation")
    return spec


def takes_no_modulation(spec: LearnerDeclaration) -> bool:
    """A learner that declares only the unmodulated kind (PPO, SAC) runs with the unmodulated
    scheme without the modulation group naming it (``agent=ppo_car protocol=crash_count``)."""
    return tuple(spec.modulations) == (UNMODULATED,)


def build_learner(agent_cfg: Any, modulation_cfg: Any, env: EnvDeclaration, batch_size: int,
                  rng: BatchRNG) -> Learner:
    """The batched learner of a validated (agent, modulation) pair on ``env`` (with its
    ``data``), its modulation built first and handed to it.

    Raises:
        ConfigError: the pairing does not fit (see :func:`check_pairing`).
    """
    spec = check_pairing(agent_cfg, modulation_cfg, env)
    if takes_no_modulation(spec):
        unmodulated = MODULATIONS.lookup(usable_modulations((UNMODULATED,), env)[0], "modulation")
        modulation_cfg = unmodulated.config_class()
    cls = learner_class(agent_cfg)
    n_pre, n_post = cls.sample_shape(agent_cfg, env)
    modulation = build_modulation(modulation_cfg, ModulationContext(int(batch_size), env, n_pre,
                                                                    n_post))
    return cls(agent_cfg, modulation, env, int(batch_size), rng)
