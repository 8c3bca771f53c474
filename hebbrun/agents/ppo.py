"""PPO baseline (stable-baselines3, CPU torch, one thread per process).

Public API (used by the ``angle_sweep`` protocol and by any protocol that trains PPO on a
gymnasium env, e.g. ``cartpole_solve``):

- :class:`PPOConfig`: schema of ``conf/agent/ppo.yaml`` / ``ppo_seed.yaml``.
- :func:`train_ppo`: train on ``env_fn`` for at most ``total_steps`` env steps, calling
  ``on_episode(episode_index, episode_return, episode_length)`` after every finished
  training episode (in env-index order within a step, so deterministic); returning True
  stops training. A ``cartpole_solve`` protocol needs only this::

      returns = []
      def on_episode(i, ret, length):
          returns.append(ret)
          return len(returns) >= 100 and np.mean(returns[-100:]) >= 195.0
      model = train_ppo(lambda: gym.make("CartPole-v0"), agent_cfg, seed, 200_000,
                        on_episode, progress)

- :class:`PPOTrainer`: the same with access to ``trainer.model`` while training (for
  evaluation at checkpoints from inside ``on_episode``).
- :func:`evaluate_policy` (any gymnasium env, sequential) and :func:`evaluate_batched`
  (a :class:`~hebbrun.envs.double_pendulum.DoublePendulumBatch`, all episodes at once).
- :func:`make_vec_env`: the training vector env: the batched numpy double pendulum when
  ``env_fn`` builds one and ``agent.batched_env`` is true, else a DummyVecEnv of
  ``agent.n_envs`` copies; both wrapped in VecMonitor.

Determinism: an integer seed (the protocols derive it from the job's SeedSequence) seeds
torch, SB3's samplers and the envs; with one torch thread the same seed gives the same
episodes. stable-baselines3/torch are imported lazily so that loading the config registry
stays cheap.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import gymnasium as gym
import numpy as np

from hebbrun.config import ConfigError, bounded, register_schema

if TYPE_CHECKING:  # pragma: no cover
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv

EpisodeCallback = Callable[[int, float, int], bool]
EnvFactory = Callable[[], gym.Env]

ACTIVATIONS = ("relu", "tanh")


@register_schema("agent", "ppo")
@dataclass
class PPOConfig:
    """Schema of the PPO agent (stable-baselines3 ``PPO`` arguments + vectorisation).

    Attributes:
        n_envs: parallel training envs; n_steps is per env (rollout = n_envs * n_steps).
        batch_size: minibatch size of the SGD epochs.
        net_arch_pi, net_arch_vf: hidden layers of the separate actor and critic networks.
        activation: ``relu`` or ``tanh`` hidden activation.
        ortho_init: SB3's orthogonal initialisation (False: PyTorch's default init).
        adam_eps: Adam epsilon.
        batched_env: train on the batched numpy env when the env supports it (double
            pendulum); otherwise, or when false, a DummyVecEnv of gymnasium envs.
        threads: torch intra-op threads of the process.
        lr_schedule: ``constant``, or ``linear``: the learning rate falls linearly from
            ``learning_rate`` to ``learning_rate * lr_final_fraction`` over the step budget of
            the trainer (``total_steps`` of the first :meth:`PPOTrainer.learn` call, or
            ``schedule_steps``), then stays there.
        lr_final_fraction: see ``lr_schedule``.
    """

    name: str = "ppo"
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
    #: batched numpy double pendulum (else DummyVecEnv of gymnasium envs)
    batched_env: bool = True
    threads: int = bounded(1, min=1)
    #: constant | linear (to learning_rate * lr_final_fraction over the step budget)
    lr_schedule: Literal["constant", "linear"] = "constant"
    lr_final_fraction: float = bounded(0.0, min=0.0)


LR_SCHEDULES = ("constant", "linear")


def _get(cfg: Any, key: str) -> Any:
    return cfg[key] if isinstance(cfg, dict) else getattr(cfg, key)


def _get_default(cfg: Any, key: str, default: Any) -> Any:
    if isinstance(cfg, dict):
        return cfg.get(key, default)
    return getattr(cfg, key, default)


def check_config(cfg: Any) -> None:
    """Raise ConfigError on values SB3 would reject later with a less clear message."""
    if _get(cfg, "activation") not in ACTIVATIONS:
        raise ConfigError(f"agent.activation: unknown '{_get(cfg, 'activation')}' "
                          f"(known: {', '.join(ACTIVATIONS)})")
    schedule = _get_default(cfg, "lr_schedule", "constant")
    if schedule not in LR_SCHEDULES:
        raise ConfigError(f"agent.lr_schedule: unknown '{schedule}' "
                          f"(known: {', '.join(LR_SCHEDULES)})")
    for key in ("n_envs", "n_steps", "batch_size", "n_epochs"):
        if int(_get(cfg, key)) < 1:
            raise ConfigError(f"agent.{key}: must be >= 1, got {_get(cfg, key)}")


def _vec_env_classes():
    """The SB3 vector-env adapter of the batched double pendulum (built on first use)."""
    global _BATCHED_VEC_ENV
    if _BATCHED_VEC_ENV is not None:
        return _BATCHED_VEC_ENV
    from stable_baselines3.common.vec_env import VecEnv

    class DoublePendulumVecEnv(VecEnv):
        """SB3 VecEnv over a :class:`DoublePendulumBatch` with auto-reset (SB3 semantics:
        ``terminal_observation`` and ``TimeLimit.truncated`` in the infos)."""

        def __init__(self, batch) -> None:
            self.batch = batch
            super().__init__(batch.batch_size, batch.observation_space, batch.action_space)
            self._actions: np.ndarray | None = None

        def reset(self):
            if self._seeds[0] is not None:
                self.batch.seed(self._seeds[0])
            self._reset_seeds()
            self._reset_options()
            return self.batch.reset()

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.asarray(actions)

        def step_wait(self):
            obs, rewards, terminated, truncated = self.batch.step(self._actions)
            dones = terminated | truncated
            infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
            if dones.any():
                for i in np.flatnonzero(dones):
                    infos[i]["terminal_observation"] = obs[i].copy()
                    infos[i]["TimeLimit.truncated"] = bool(truncated[i])
                self.batch.reset_where(dones)
                obs = self.batch.observations()
            return obs, rewards.astype(np.float32), dones, infos

        def close(self) -> None:
            pass

        def get_attr(self, attr_name, indices=None):
            return [getattr(self.batch.single, attr_name) for _ in self._get_indices(indices)]

        def set_attr(self, attr_name, value, indices=None) -> None:
            setattr(self.batch.single, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [getattr(self.batch.single, method_name)(*args, **kwargs)
                    for _ in self._get_indices(indices)]

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False for _ in self._get_indices(indices)]

    _BATCHED_VEC_ENV = DoublePendulumVecEnv
    return DoublePendulumVecEnv


_BATCHED_VEC_ENV = None


def make_vec_env(env_fn: EnvFactory, agent_cfg: Any, seed: int) -> "VecEnv":
    """The monitored training vector env of ``agent_cfg.n_envs`` copies of ``env_fn()``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    from hebbrun.envs.double_pendulum import DoublePendulumBatch, DoublePendulumCartEnv

    n_envs = int(_get(agent_cfg, "n_envs"))
    probe = env_fn()
    if bool(_get(agent_cfg, "batched_env")) and isinstance(probe.unwrapped, DoublePendulumCartEnv) \
            and probe.unwrapped is probe:
        batch = DoublePendulumBatch.from_env(probe, n_envs, seed)
        venv = _vec_env_classes()(batch)
    else:
        probe.close()
        venv = DummyVecEnv([env_fn for _ in range(n_envs)])
    venv.seed(seed)
    return VecMonitor(venv)


def _policy_kwargs(cfg: Any) -> dict[str, Any]:
    import torch.nn as nn

    activation = {"relu": nn.ReLU, "tanh": nn.Tanh}[_get(cfg, "activation")]
    return {
        "net_arch": {"pi": list(_get(cfg, "net_arch_pi")), "vf": list(_get(cfg, "net_arch_vf"))},
        "activation_fn": activation,
        "ortho_init": bool(_get(cfg, "ortho_init")),
        "optimizer_kwargs": {"eps": float(_get(cfg, "adam_eps"))},
    }


class PPOTrainer:
    """A PPO model on its training vector env, trained in one or more :meth:`learn` calls.

    Args:
        env_fn: builds one gymnasium env (called ``n_envs`` times, or once to probe).
        agent_cfg: a :class:`PPOConfig` (or DictConfig/dict with its fields).
        seed: integer seed of torch, the SB3 samplers and the training envs.
        schedule_steps: step budget of a ``linear`` lr schedule (default: the
            ``total_steps`` of the first :meth:`learn` call).
    """

    def __init__(self, env_fn: EnvFactory, agent_cfg: Any, seed: int,
                 schedule_steps: int | None = None) -> None:
        import torch
        from stable_baselines3 import PPO

        check_config(agent_cfg)
        torch.set_num_threads(int(_get(agent_cfg, "threads")))
        self.seed = int(seed) % (2**31)
        self.vec_env = make_vec_env(env_fn, agent_cfg, self.seed)
        n_envs = int(_get(agent_cfg, "n_envs"))
        rollout = n_envs * int(_get(agent_cfg, "n_steps"))
        batch_size = min(int(_get(agent_cfg, "batch_size")), rollout)
        self.schedule_steps = schedule_steps
        self.steps = 0
        lr0 = float(_get(agent_cfg, "learning_rate"))
        learning_rate: Any = lr0
        if _get_default(agent_cfg, "lr_schedule", "constant") == "linear":
            final = lr0 * float(_get_default(agent_cfg, "lr_final_fraction", 0.0))

            def learning_rate(_progress_remaining: float) -> float:
                # by the trainer's own step count: SB3's progress restarts with each learn()
                total = self.schedule_steps or 1
                done = min(1.0, self.steps / total)
                return lr0 + (final - lr0) * done

        self.model = PPO(
            "MlpPolicy",
            self.vec_env,
            learning_rate=learning_rate,
            n_steps=int(_get(agent_cfg, "n_steps")),
            batch_size=batch_size,
            n_epochs=int(_get(agent_cfg, "n_epochs")),
            gamma=float(_get(agent_cfg, "gamma")),
            gae_lambda=float(_get(agent_cfg, "gae_lambda")),
            clip_range=float(_get(agent_cfg, "clip_range")),
            ent_coef=float(_get(agent_cfg, "ent_coef")),
            vf_coef=float(_get(agent_cfg, "vf_coef")),
            max_grad_norm=float(_get(agent_cfg, "max_grad_norm")),
            normalize_advantage=bool(_get(agent_cfg, "normalize_advantage")),
            policy_kwargs=_policy_kwargs(agent_cfg),
            seed=self.seed,
            device="cpu",
            verbose=0,
        )
        self.episodes = 0

    def learn(self, total_steps: int, on_episode: EpisodeCallback | None = None,
              progress: Callable[..., Any] | None = None, desc: str = "ppo") -> "PPO":
        """Train until ``total_steps`` env steps (in all) or until ``on_episode`` returns True."""
        from stable_baselines3.common.callbacks import BaseCallback

        trainer = self
        if self.schedule_steps is None:
            self.schedule_steps = int(total_steps)
        bar = progress(total=int(total_steps), desc=desc, unit="step") if progress else None

        class _EpisodeHook(BaseCallback):
            def _on_step(self) -> bool:
                n = self.training_env.num_envs
                trainer.steps += n
                if bar is not None:
                    bar.update(n)
                stop = False
                for info in self.locals["infos"]:
                    episode = info.get("episode")
                    if episode is None:
                        continue
                    index = trainer.episodes
                    trainer.episodes += 1
                    if on_episode is not None and on_episode(index, float(episode["r"]),
                                                             int(episode["l"])):
                        stop = True
                return not stop

        remaining = int(total_steps) - self.steps
        try:
            if remaining > 0:
                self.model.learn(remaining, callback=_EpisodeHook(), reset_num_timesteps=False,
                                 progress_bar=False)
        finally:
            if bar is not None:
                bar.close()
        return self.model


def train_ppo(env_fn: EnvFactory, agent_cfg: Any, seed: int, total_steps: int,
              on_episode: EpisodeCallback | None = None,
              progress: Callable[..., Any] | None = None) -> "PPO":
    """Train PPO on ``env_fn`` for at most ``total_steps`` steps; see the module docstring."""
    return PPOTrainer(env_fn, agent_cfg, seed).learn(total_steps, on_episode, progress)


def evaluate_policy(model: "PPO", env_fn: EnvFactory, episodes: int, seed: int,
                    deterministic: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(returns, lengths) of ``episodes`` sequential episodes of any gymnasium env."""
    env = env_fn()
    returns, lengths = np.zeros(episodes), np.zeros(episodes, dtype=np.int64)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=deterministic)
            if isinstance(env.action_space, gym.spaces.Discrete):
                action = int(action)
            obs, reward, terminated, truncated, _ = env.step(action)
            returns[i] += float(reward)
            lengths[i] += 1
            done = terminated or truncated
    env.close()
    return returns, lengths


def evaluate_batched(act: Callable[[np.ndarray], np.ndarray], batch) -> dict[str, np.ndarray]:
    """Run one episode on every cart of ``batch`` (a DoublePendulumBatch) at once.

    Args:
        act: maps observations (B, 6) to actions (B,) (e.g. a deterministic PPO policy or
            an LQR controller); finished carts keep stepping but are masked out.
    Returns:
        ``return``, ``length`` and ``balanced`` (reached the horizon) per cart.
    """
    obs = batch.reset()
    alive = np.ones(batch.batch_size, dtype=bool)
    length = np.zeros(batch.batch_size, dtype=np.int64)
    balanced = np.zeros(batch.batch_size, dtype=bool)
    while alive.any():
        obs, _, terminated, truncated = batch.step(act(obs))
        length += alive
        balanced |= alive & truncated
        alive &= ~(terminated | truncated)
    return {"return": length.astype(np.float64), "length": length, "balanced": balanced}


def policy_actor(model: "PPO", deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
    """Observations -> actions of a trained model (batched predict, no RNG when deterministic)."""

    def act(obs: np.ndarray) -> np.ndarray:
        actions, _ = model.predict(obs, deterministic=deterministic)
        return np.asarray(actions)

    return act
