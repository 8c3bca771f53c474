"""PPO baseline (stable-baselines3, CPU torch, one thread per process).

:class:`PPOLearner` is the agent ``ppo`` behind the learner interface
(:mod:`hebbrun.agents.base`): it learns in its own training loop (``learns: trainer``;
:meth:`PPOLearner.train` per seed on a gymnasium env factory) and acts with each seed's
trained (or loaded) policy; its saved state is SB3's zip. Protocols drive it through that
interface; the functions below are its building blocks:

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
- :func:`evaluate_policy` (any gymnasium env, sequential); batched evaluation of any policy
  on a DoublePendulumBatch is :func:`hebbrun.protocols.evaluation.evaluate_batched`.
- :func:`make_vec_env`: the training vector env: the batched numpy double pendulum
  (:mod:`hebbrun.agents.sb3_vec_env`) when ``env_fn`` builds one and ``agent.batched_env``
  is true, else a DummyVecEnv of ``agent.n_envs`` copies; both wrapped in VecMonitor.

Every model gets a logger that writes nothing (SB3 would otherwise create an empty
``SB3-<date>`` folder in the system temp dir per model).

Determinism: an integer seed (the protocols derive it from the job's SeedSequence) seeds
torch, SB3's samplers and the envs; with one torch thread the same seed gives the same
episodes. stable-baselines3/torch are imported lazily so that loading the config registry
stays cheap.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import gymnasium as gym
import numpy as np

from hebbrun.agents.base import EnvSpec, Learner, LearnerSpec, register_agent
from hebbrun.config import bounded
from hebbrun.modulation.base import UNMODULATED, Modulation
from hebbrun.rng import BatchRNG

if TYPE_CHECKING:  # pragma: no cover
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv

EpisodeCallback = Callable[[int, float, int], bool]
EnvFactory = Callable[[], gym.Env]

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


def _get(cfg: Any, key: str) -> Any:
    return cfg[key] if isinstance(cfg, dict) else getattr(cfg, key)


def _get_default(cfg: Any, key: str, default: Any) -> Any:
    if isinstance(cfg, dict):
        return cfg.get(key, default)
    return getattr(cfg, key, default)


def make_vec_env(env_fn: EnvFactory, agent_cfg: Any, seed: int) -> "VecEnv":
    """The monitored training vector env of ``agent_cfg.n_envs`` copies of ``env_fn()``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    from hebbrun.agents.sb3_vec_env import double_pendulum_vec_env
    from hebbrun.envs.double_pendulum import DoublePendulumBatch, DoublePendulumCartEnv

    n_envs = int(_get(agent_cfg, "n_envs"))
    probe = env_fn()
    if bool(_get(agent_cfg, "batched_env")) and isinstance(probe.unwrapped, DoublePendulumCartEnv) \
            and probe.unwrapped is probe:
        batch = DoublePendulumBatch.from_env(probe, n_envs, seed)
        venv = double_pendulum_vec_env(batch)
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
        from stable_baselines3.common.logger import Logger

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
        self.model.set_logger(Logger(folder=None, output_formats=[]))  # writes nothing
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


def policy_actor(model: "PPO", deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
    """Observations -> actions of a trained model (batched predict, no RNG when deterministic)."""

    def act(obs: np.ndarray) -> np.ndarray:
        actions, _ = model.predict(obs, deterministic=deterministic)
        return np.asarray(actions)

    return act


@register_agent
class PPOLearner(Learner):
    """B seeds of PPO, each its own SB3 model: trained by :meth:`train` (its own loop on
    a gymnasium env) or loaded by :meth:`load` (SB3's zip), then driven with :meth:`act` or
    :meth:`policy`. It takes no modulation. (Learning online inside act/observe, e.g. on the
    car track, is not implemented: the declaration says ``learns: trainer``.)"""

    name = "ppo"
    config_class = PPOConfig
    artifact_suffix = ".zip"

    @classmethod
    def spec(cls, cfg: Any, env: EnvSpec) -> LearnerSpec:
        return LearnerSpec(observation_dims=None, action=env.action, action_dims=None,
                           learns="trainer", modulations=(UNMODULATED,), env_features=("make_env",))

    def __init__(self, cfg: Any, modulation: Modulation, env: EnvSpec, batch_size: int,
                 rng: BatchRNG) -> None:
        self.cfg = cfg
        self.env = env
        self.batch_size = int(batch_size)
        self.diverged = np.zeros(self.batch_size, dtype=bool)
        self.trainers: list[PPOTrainer | None] = [None] * self.batch_size
        self.models: list[Any] = [None] * self.batch_size

    def _model(self, index: int):
        model = self.models[index]
        if model is None:
            raise RuntimeError(f"ppo seed {index} has no model yet: train() or load() it first")
        return model

    def train(self, index: int, make_env: EnvFactory, seed: int, total_steps: int,
              on_episode: EpisodeCallback | None = None,
              progress: Callable[..., Any] | None = None, desc: str = "ppo",
              schedule_steps: int | None = None) -> None:
        """Train seed ``index`` (see :class:`PPOTrainer`); ``on_episode`` may call
        :meth:`policy` / :meth:`trained_steps` of this seed while it trains."""
        trainer = PPOTrainer(make_env, self.cfg, seed, schedule_steps=schedule_steps)
        self.trainers[index], self.models[index] = trainer, trainer.model
        try:
            trainer.learn(total_steps, on_episode, progress, desc=desc)
        finally:
            trainer.vec_env.close()

    def trained_steps(self, index: int) -> int:
        trainer = self.trainers[index]
        return 0 if trainer is None else trainer.steps

    def policy(self, index: int, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        return policy_actor(self._model(index), deterministic=deterministic)

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Each seed's policy on its observation: sampled where ``learning``, the mode
        elsewhere (no learning happens here)."""
        actions = [self._model(b).predict(observation[b:b + 1], deterministic=not learning[b])[0]
                   for b in range(self.batch_size)]
        return np.concatenate([np.asarray(a) for a in actions])

    def state_dict(self) -> dict[str, np.ndarray]:
        """The policy parameters of every seed, stacked (all seeds need a model)."""
        params = [self._model(b).policy.state_dict() for b in range(self.batch_size)]
        return {key: np.stack([p[key].detach().cpu().numpy() for p in params])
                for key in params[0]}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        import torch

        for b in range(self.batch_size):
            policy = self._model(b).policy
            policy.load_state_dict({key: torch.as_tensor(np.asarray(value)[b])
                                    for key, value in state.items()})

    def save(self, index: int, path: str | Path) -> Path:
        """SB3's zip of seed ``index``'s model."""
        path = Path(path).with_suffix(self.artifact_suffix)
        self._model(index).save(path)
        return path

    def load(self, index: int, path: str | Path) -> None:
        from stable_baselines3 import PPO
        from stable_baselines3.common.logger import Logger

        self.models[index] = PPO.load(Path(path), device="cpu")
        self.models[index].set_logger(Logger(folder=None, output_formats=[]))
