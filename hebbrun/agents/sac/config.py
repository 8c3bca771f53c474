"""The SAC agents' config schemas (``conf/agent/sac_car.yaml``, ``sac_car_sb3.yaml``) and the
:class:`~hebbrun.rl.sac.SACHyperparameters` built from them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from hebbrun.core.config import bounded, schema_instance


@dataclass
class SACConfig:
    """Schema of the batched SAC agent (:mod:`hebbrun.rl.sac`): stable-baselines3's ``SAC``
    hyperparameters under the same names (``agent=sac_car_sb3`` is SB3 itself).

    Attributes:
        buffer_size: replay capacity per seed (SB3's default 10^6 is 2 GB at 20 seeds on the
            car; 10^5 holds the last 100,000 ticks).
        learning_starts: ticks of uniform random actions before learning.
        train_freq, gradient_steps: a training of ``gradient_steps`` gradient steps every
            ``train_freq`` ticks (SB3's semantics; -1: as many as ticks collected).
        ent_coef: ``auto`` (learned from 1), ``auto_<initial value>`` or a number (fixed), as
            a string.
        target_entropy: ``auto`` (-controls) or a number, as a string.
        net_arch: hidden layers of the actor and of each critic (SB3's default [256, 256]
            costs some 60 times the arithmetic of [64, 64] per gradient step).
        threads: torch intra-op threads of the process.
        normalize_reward: scale the rewards of each sampled minibatch by the running standard
            deviation of the discounted return, per seed, as SB3's ``VecNormalize(norm_obs=
            False, norm_reward=True, gamma=gamma)`` does for SAC (the replay keeps the raw
            reward; :mod:`hebbrun.rl.normalize`); false: the raw reward.
        clip_reward: the normalised reward is clipped to [-clip_reward, clip_reward]
            (VecNormalize's 10).
    """

    name: str = "sac"
    learning_rate: float = bounded(3e-4, above=0.0)
    buffer_size: int = bounded(100_000, min=1)
    learning_starts: int = bounded(100, min=0)
    batch_size: int = bounded(64, min=1)
    tau: float = bounded(0.005, min=0.0, max=1.0)
    gamma: float = bounded(0.99, min=0.0, max=1.0)
    train_freq: int = bounded(1, min=1)
    gradient_steps: int = bounded(1, min=-1)
    ent_coef: str = "auto"
    target_update_interval: int = bounded(1, min=1)
    target_entropy: str = "auto"
    net_arch: list[int] = bounded(default_factory=lambda: [64, 64], min=1)
    activation: Literal["relu", "tanh"] = "relu"
    adam_eps: float = 1e-8
    threads: int = bounded(1, min=1)
    normalize_reward: bool = False
    clip_reward: float = bounded(10.0, above=0.0)


@dataclass
class SB3SACConfig(SACConfig):
    """Schema of the stable-baselines3 SAC agent (the reference of ``sac``): the same
    fields."""

    name: str = "sac_sb3"


def as_sac_config(cfg: Any, schema: type = SACConfig) -> SACConfig:
    """The schema instance of a validated config node, a mapping or the dataclass itself."""
    return cfg if isinstance(cfg, SACConfig) else schema_instance(schema, cfg or {})


def _number_or_word(value: str, words: tuple[str, ...]) -> str | float:
    """``auto``-style words stay strings, anything else is a number."""
    text = str(value)
    if text in words or text.startswith("auto_"):
        return text
    return float(text)


def check_sac_config(cfg: SACConfig, where: str) -> None:
    """Raise ConfigError (one line) for an ``ent_coef`` / ``target_entropy`` that is neither
    a number nor ``auto`` (``auto_<value>`` for ent_coef)."""
    from hebbrun.core.config import ConfigError

    for key, words in (("ent_coef", ("auto",)), ("target_entropy", ("auto",))):
        text = str(getattr(cfg, key))
        try:
            value = _number_or_word(text, words)
            if key == "ent_coef" and isinstance(value, str) and value.startswith("auto_"):
                value = float(value[5:])
            if isinstance(value, float) and not value == value:  # NaN
                raise ValueError
        except ValueError:
            raise ConfigError(f"{where}.{key}: a number or auto"
                              f"{' (or auto_<initial value>)' if key == 'ent_coef' else ''}, "
                              f"got '{text}'") from None
        if key == "ent_coef" and isinstance(value, float) and value <= 0:
            raise ConfigError(f"{where}.ent_coef: must be positive, got '{text}'")
        if key == "target_entropy" and text.startswith("auto_"):
            raise ConfigError(f"{where}.target_entropy: a number or auto, got '{text}'")


def hyperparameters(cfg: SACConfig):
    """The :class:`~hebbrun.rl.sac.SACHyperparameters` of a config."""
    from hebbrun.rl.sac import SACHyperparameters

    return SACHyperparameters(
        learning_rate=cfg.learning_rate, buffer_size=cfg.buffer_size,
        learning_starts=cfg.learning_starts, batch_size=cfg.batch_size, tau=cfg.tau,
        gamma=cfg.gamma, train_freq=cfg.train_freq, gradient_steps=cfg.gradient_steps,
        ent_coef=_number_or_word(cfg.ent_coef, ("auto",)),
        target_update_interval=cfg.target_update_interval,
        target_entropy=_number_or_word(cfg.target_entropy, ("auto",)),
        net_arch=list(cfg.net_arch), activation=cfg.activation, adam_eps=cfg.adam_eps)


def sb3_arguments(cfg: SACConfig) -> dict[str, Any]:
    """The keyword arguments of stable-baselines3's ``SAC`` for the same settings."""
    import torch.nn as nn

    return dict(learning_rate=cfg.learning_rate, buffer_size=cfg.buffer_size,
                learning_starts=cfg.learning_starts, batch_size=cfg.batch_size, tau=cfg.tau,
                gamma=cfg.gamma, train_freq=cfg.train_freq, gradient_steps=cfg.gradient_steps,
                ent_coef=_number_or_word(cfg.ent_coef, ("auto",)),
                target_update_interval=cfg.target_update_interval,
                target_entropy=_number_or_word(cfg.target_entropy, ("auto",)),
                policy_kwargs={"net_arch": list(cfg.net_arch),
                               "activation_fn": {"relu": nn.ReLU, "tanh": nn.Tanh}[cfg.activation],
                               "optimizer_kwargs": {"eps": cfg.adam_eps}})
