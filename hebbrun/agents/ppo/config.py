"""The batched PPO agent's config schema (``conf/agent/ppo.yaml``, ``ppo_car.yaml``) and the
:class:`~hebbrun.rl.ppo.PPOHyperparameters` built from it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from hebbrun.core.config import bounded, schema_instance
from hebbrun.core.declarations import UNMODULATED, EnvDeclaration, LearnerDeclaration


def ppo_declaration(env: EnvDeclaration, trainer_feature: str,
                    trains_batched: bool = False) -> LearnerDeclaration:
    """What a PPO learner (batched or the SB3 reference) declares on ``env``: online from the
    protocol's reward on a tick env (the car), else its own training loop on the env's
    ``trainer_feature`` (``make_vector_env`` for the batched trainer, ``make_env`` for SB3's)."""
    if env.make_env is None:
        return LearnerDeclaration(observation_dims=None, action=env.action, action_dims=None,
                                  learns="online", modulations=(UNMODULATED,),
                                  env_features=("episode_reward",), uses_reward=True,
                                  role="learns from the protocol's reward")
    return LearnerDeclaration(observation_dims=None, action=env.action, action_dims=None,
                              learns="trainer", modulations=(UNMODULATED,),
                              env_features=(trainer_feature,), trains_batched=trains_batched)


@dataclass
class PPOSettings:
    """stable-baselines3's ``PPO`` hyperparameters under its names, with hebbrun's defaults
    (tuned on the double pendulum): the fields the batched PPO (:class:`BatchedPPOConfig`) and
    the SB3 reference (:class:`~hebbrun.agents.ppo_sb3.config.PPOConfig`) share, so that both
    agents run with the same settings unless a config says otherwise.

    Attributes:
        n_envs: training envs per seed in the training-loop mode (cart-pole, the double
            pendulum); n_steps is per env (rollout = n_envs * n_steps).
        batch_size: minibatch size of the SGD epochs.
        net_arch_pi, net_arch_vf: hidden layers of the separate actor and critic networks.
        activation: ``relu`` or ``tanh`` hidden activation.
        ortho_init: SB3's orthogonal initialisation (False: PyTorch's default init).
        adam_eps: Adam epsilon.
        threads: torch intra-op threads of the process (1: the bit-identity across batch
            sizes holds).
        lr_schedule: ``constant``, or ``linear``: from ``learning_rate`` to ``learning_rate *
            lr_final_fraction`` over the step budget per seed, then constant.
        log_std_init: initial log standard deviation of the Gaussian policy (continuous
            actions only; SB3's default 0 is a standard deviation of 1, the whole width of
            the car's [0, 1] controls).
    """

    name: str = ""
    learning_rate: float = bounded(1e-3, above=0.0)
    n_envs: int = bounded(8, min=1)
    #: per env
    n_steps: int = bounded(256, min=1)
    batch_size: int = bounded(256, min=1)
    n_epochs: int = bounded(10, min=1)
    gamma: float = bounded(0.99, min=0.0, max=1.0)
    gae_lambda: float = bounded(0.95, min=0.0, max=1.0)
    clip_range: float = bounded(0.2, above=0.0)
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    normalize_advantage: bool = True
    net_arch_pi: list[int] = bounded(default_factory=lambda: [64, 64], min=1)
    net_arch_vf: list[int] = bounded(default_factory=lambda: [64, 64], min=1)
    activation: Literal["relu", "tanh"] = "tanh"
    ortho_init: bool = True
    adam_eps: float = 1e-5
    threads: int = bounded(1, min=1)
    #: constant | linear (to learning_rate * lr_final_fraction over the step budget)
    lr_schedule: Literal["constant", "linear"] = "constant"
    lr_final_fraction: float = bounded(0.0, min=0.0)
    #: initial log standard deviation of the Gaussian policy (continuous actions only)
    log_std_init: float = 0.0


@dataclass
class BatchedPPOConfig(PPOSettings):
    """Schema of the batched PPO agent (:mod:`hebbrun.rl.ppo`): :class:`PPOSettings` plus two
    of SB3's arguments the SB3 agent passes through ``sb3_kwargs``. Learning online (the car)
    each seed has the protocol's one car: n_envs is not used there (a log line says so).

    Attributes:
        clip_range_vf: clipping of the value change (null: none, SB3's default).
        target_kl: a seed stops its update once its approximate KL exceeds 1.5 * target_kl
            (null: never, SB3's default).
        clip_grad: ``joint`` (SB3: one gradient norm over actor and critic, clipped at
            max_grad_norm) or ``separate`` (each clipped at max_grad_norm by its own norm, so
            that a large value loss cannot shrink the actor's step).
        normalize_reward: divide the protocol's / env's reward by the running standard
            deviation of the discounted return, per seed, as SB3's ``VecNormalize(norm_obs=
            False, norm_reward=True, gamma=gamma)`` does (:mod:`hebbrun.rl.normalize`);
            false: the raw reward (SB3's PPO without a wrapper).
        clip_reward: the normalised reward is clipped to [-clip_reward, clip_reward]
            (VecNormalize's 10).
    """

    name: str = "ppo"
    clip_range_vf: float | None = None
    target_kl: float | None = None
    #: joint (SB3) | separate: actor and critic each clipped at max_grad_norm
    clip_grad: Literal["joint", "separate"] = "joint"
    normalize_reward: bool = False
    clip_reward: float = bounded(10.0, above=0.0)


def as_batched_ppo_config(cfg: Any) -> BatchedPPOConfig:
    """The :class:`BatchedPPOConfig` of a validated config node, a mapping or the dataclass."""
    return cfg if isinstance(cfg, BatchedPPOConfig) else schema_instance(BatchedPPOConfig,
                                                                         cfg or {})


def hyperparameters(cfg: BatchedPPOConfig, rollout_steps: int,
                    schedule_steps: int | None = None):
    """The :class:`~hebbrun.rl.ppo.PPOHyperparameters` of a config; the minibatch is at most
    the rollout (``rollout_steps`` samples per seed), as hebbrun's SB3 learner sets it."""
    from hebbrun.rl.ppo import PPOHyperparameters

    return PPOHyperparameters(
        learning_rate=cfg.learning_rate, n_steps=cfg.n_steps,
        batch_size=min(cfg.batch_size, rollout_steps), n_epochs=cfg.n_epochs, gamma=cfg.gamma,
        gae_lambda=cfg.gae_lambda, clip_range=cfg.clip_range, clip_range_vf=cfg.clip_range_vf,
        normalize_advantage=cfg.normalize_advantage, ent_coef=cfg.ent_coef,
        vf_coef=cfg.vf_coef, max_grad_norm=cfg.max_grad_norm, clip_grad=cfg.clip_grad,
        target_kl=cfg.target_kl,
        net_arch_pi=list(cfg.net_arch_pi), net_arch_vf=list(cfg.net_arch_vf),
        activation=cfg.activation, ortho_init=cfg.ortho_init, log_std_init=cfg.log_std_init,
        adam_eps=cfg.adam_eps, lr_schedule=cfg.lr_schedule,
        lr_final_fraction=cfg.lr_final_fraction, schedule_timesteps=schedule_steps)
