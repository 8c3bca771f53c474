"""The SB3 PPO agent's config schema (``conf/agent/ppo_sb3.yaml``, ``ppo_seed.yaml``,
``ppo_car_sb3.yaml``) and the stable-baselines3 model built from it (:func:`make_model`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hebbrun.agents.ppo.config import PPOSettings
from hebbrun.agents.rl_extra import require_rl_extra
from hebbrun.core.config import schema_instance

if TYPE_CHECKING:  # pragma: no cover
    from stable_baselines3 import PPO


@dataclass
class PPOConfig(PPOSettings):
    """Schema of the SB3 PPO agent: the shared :class:`~hebbrun.agents.ppo.config.PPOSettings`
    (stable-baselines3 ``PPO`` arguments) plus vectorisation and SB3's own extras.

    Attributes:
        batched_env: train on the env's natively batched vector env when it declares one
            (``native_batch``: the double pendulum); otherwise, or when false, a DummyVecEnv
            of gymnasium envs.
        sb3_kwargs, tensorboard_log: see the fields.

    The learning-rate schedule's step budget is that of the trainer (``total_steps`` of the
    first :meth:`PPOTrainer.learn` call, or ``schedule_steps``). On an env without a gymnasium
    factory (the car track) the agent learns online from the protocol's ticks
    (:mod:`hebbrun.agents.ppo_sb3.online`): one env per seed, so ``n_envs`` must be 1 there
    and the rollout is ``n_steps`` ticks.
    """

    name: str = "ppo_sb3"
    #: the env's natively batched vector env when it has one (else DummyVecEnv)
    batched_env: bool = True
    #: any further argument of stable_baselines3.PPO (``+agent.sb3_kwargs.target_kl=0.02``);
    #: names are checked against PPO's signature when the experiment is built
    sb3_kwargs: dict[str, Any] = field(default_factory=dict)
    #: folder for SB3's TensorBoard logs (one sub-folder per seed; needs the
    #: ``[tensorboard]`` extra), or null for none
    tensorboard_log: str | None = None


def as_ppo_config(cfg: Any) -> PPOConfig:
    """The :class:`PPOConfig` of a validated config node, a mapping or the dataclass itself:
    what the PPO components read, so that nothing re-casts or re-defaults a value."""
    return cfg if isinstance(cfg, PPOConfig) else schema_instance(PPOConfig, cfg or {})


#: PPO arguments hebbrun sets itself: from PPOConfig fields, or fixed
_OWN_ARGUMENTS = {
    "learning_rate": "agent.learning_rate", "n_steps": "agent.n_steps",
    "batch_size": "agent.batch_size", "n_epochs": "agent.n_epochs", "gamma": "agent.gamma",
    "gae_lambda": "agent.gae_lambda", "clip_range": "agent.clip_range",
    "ent_coef": "agent.ent_coef", "vf_coef": "agent.vf_coef",
    "max_grad_norm": "agent.max_grad_norm", "normalize_advantage": "agent.normalize_advantage",
    "tensorboard_log": "agent.tensorboard_log", "policy": "hebbrun (MlpPolicy)",
    "env": "hebbrun (the protocol's env)", "seed": "hebbrun (from the job's seed)",
    "device": "hebbrun (cpu)", "verbose": "hebbrun", "_init_setup_model": "hebbrun",
}
#: policy_kwargs hebbrun sets from PPOConfig fields
_OWN_POLICY_ARGUMENTS = {
    "net_arch": "agent.net_arch_pi / agent.net_arch_vf", "activation_fn": "agent.activation",
    "ortho_init": "agent.ortho_init", "optimizer_kwargs": "agent.adam_eps",
    "log_std_init": "agent.log_std_init",
}
#: set by the online mode (hebbrun.agents.ppo_sb3.online)
_ONLINE_ARGUMENTS = {"rollout_buffer_class": "hebbrun in online mode",
                     "rollout_buffer_kwargs": "hebbrun in online mode"}


def check_sb3_kwargs(cfg: Any, where: str, online: bool = False) -> None:
    """Raise ConfigError (one line, naming the key) for an ``sb3_kwargs`` entry that
    stable-baselines3's ``PPO`` does not accept or that hebbrun sets itself; also checks
    that ``tensorboard_log`` can work (the tensorboard package is installed). Without the
    ``[rl]`` extra: ConfigError naming it (:func:`require_rl_extra`)."""
    import importlib.util
    import inspect

    require_rl_extra(where, as_ppo_config(cfg).name)
    from stable_baselines3 import PPO

    from hebbrun.core.config import ConfigError, did_you_mean

    cfg = as_ppo_config(cfg)
    accepted = [name for name in inspect.signature(PPO.__init__).parameters if name != "self"]
    for key, value in cfg.sb3_kwargs.items():
        if key not in accepted:
            raise ConfigError(f"{where}.sb3_kwargs.{key}: not an argument of "
                              f"stable_baselines3.PPO{did_you_mean(key, accepted)}")
        owner = _OWN_ARGUMENTS.get(key) or (_ONLINE_ARGUMENTS.get(key) if online else None)
        if owner:
            raise ConfigError(f"{where}.sb3_kwargs.{key}: set by {owner}, not here")
        if key == "policy_kwargs":
            if not isinstance(value, dict):
                raise ConfigError(f"{where}.sb3_kwargs.policy_kwargs: must be a mapping")
            for sub in value:
                if sub in _OWN_POLICY_ARGUMENTS:
                    raise ConfigError(f"{where}.sb3_kwargs.policy_kwargs.{sub}: set by "
                                      f"{_OWN_POLICY_ARGUMENTS[sub]}, not here")
    if cfg.tensorboard_log and importlib.util.find_spec("tensorboard") is None:
        raise ConfigError(f"{where}.tensorboard_log: needs the tensorboard package "
                          "(pip install 'hebbrun[tensorboard]')")


def _policy_kwargs(cfg: PPOConfig, continuous: bool = False) -> dict[str, Any]:
    import torch.nn as nn

    activation = {"relu": nn.ReLU, "tanh": nn.Tanh}[cfg.activation]
    kwargs = {
        "net_arch": {"pi": list(cfg.net_arch_pi), "vf": list(cfg.net_arch_vf)},
        "activation_fn": activation,
        "ortho_init": cfg.ortho_init,
        "optimizer_kwargs": {"eps": cfg.adam_eps},
    }
    if continuous:
        kwargs["log_std_init"] = cfg.log_std_init
    kwargs.update(cfg.sb3_kwargs.get("policy_kwargs") or {})
    return kwargs


def make_logger(cfg: Any, seed: int):
    """A logger that writes nothing (SB3 would otherwise create an empty ``SB3-<date>``
    folder in the system temp dir per model), or SB3's TensorBoard output under
    ``tensorboard_log`` (``<folder>/ppo_seed<seed>``)."""
    from stable_baselines3.common.logger import Logger, configure

    folder = as_ppo_config(cfg).tensorboard_log
    if not folder:
        return Logger(folder=None, output_formats=[])
    return configure(str(Path(str(folder)) / f"ppo_seed{int(seed)}"), ["tensorboard"])


def make_model(env: Any, agent_cfg: Any, seed: int, learning_rate: Any, batch_size: int,
               **extra: Any) -> PPO:
    """SB3's ``PPO`` of a :class:`PPOConfig` on ``env`` (a gymnasium env or VecEnv), with the
    config's ``sb3_kwargs`` and ``extra`` arguments, on the CPU, with its logger set."""
    import gymnasium.spaces as spaces
    from stable_baselines3 import PPO

    cfg = as_ppo_config(agent_cfg)
    sb3 = {key: value for key, value in cfg.sb3_kwargs.items() if key != "policy_kwargs"}
    continuous = isinstance(env.action_space, spaces.Box)
    model = PPO(
        "MlpPolicy",
        env,
        learning_rate=learning_rate,
        n_steps=cfg.n_steps,
        batch_size=batch_size,
        n_epochs=cfg.n_epochs,
        gamma=cfg.gamma,
        gae_lambda=cfg.gae_lambda,
        clip_range=cfg.clip_range,
        ent_coef=cfg.ent_coef,
        vf_coef=cfg.vf_coef,
        max_grad_norm=cfg.max_grad_norm,
        normalize_advantage=cfg.normalize_advantage,
        policy_kwargs=_policy_kwargs(cfg, continuous),
        seed=seed,
        device="cpu",
        verbose=0,
        **sb3,
        **extra,
    )
    model.set_logger(make_logger(cfg, seed))
    return model
