"""PPO baseline (stable-baselines3, CPU torch, one thread per process).

:class:`PPOLearner` is the agent ``ppo`` behind the learner interface
(:mod:`hebbrun.agents.base`): on an env with a gymnasium factory it learns in its own
training loop (``learns: trainer``; :meth:`PPOLearner.train` per seed), on the car track it
learns online from the protocol's ticks (``learns: online``; :mod:`hebbrun.agents.ppo_online`);
it acts with each seed's policy; its saved state is SB3's zip. Protocols drive it through
that interface; the functions below are its building blocks:

- :class:`PPOConfig`: schema of ``conf/agent/ppo.yaml`` / ``ppo_seed.yaml`` / ``ppo_car.yaml``;
  :func:`make_model` builds SB3's ``PPO`` from it (``sb3_kwargs``, TensorBoard logger).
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

import io
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import gymnasium as gym
import numpy as np

from hebbrun.agents.base import Learner, register_agent
from hebbrun.core.config import bounded
from hebbrun.core.declarations import UNMODULATED, EnvDeclaration, Feedback, LearnerDeclaration
from hebbrun.core.rng import BatchRNG
from hebbrun.modulation.base import Modulation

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
        log_std_init, sb3_kwargs, tensorboard_log: see the fields.

    On an env without a gymnasium factory (the car track) the agent learns online from the
    protocol's ticks (:mod:`hebbrun.agents.ppo_online`): one env per seed, so ``n_envs``
    must be 1 there and the rollout is ``n_steps`` ticks.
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
    #: initial log standard deviation of the Gaussian policy (continuous actions only; SB3's
    #: default 0 is a standard deviation of 1, the whole width of the car's [0, 1] controls)
    log_std_init: float = 0.0
    #: any further argument of stable_baselines3.PPO (``+agent.sb3_kwargs.target_kl=0.02``);
    #: names are checked against PPO's signature when the experiment is built
    sb3_kwargs: dict[str, Any] = field(default_factory=dict)
    #: folder for SB3's TensorBoard logs (one sub-folder per seed; needs the
    #: ``[tensorboard]`` extra), or null for none
    tensorboard_log: str | None = None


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
#: set by the online mode (hebbrun.agents.ppo_online)
_ONLINE_ARGUMENTS = {"rollout_buffer_class": "hebbrun in online mode",
                     "rollout_buffer_kwargs": "hebbrun in online mode"}


def _plain(value: Any) -> Any:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(value, resolve=True) if OmegaConf.is_config(value) else value


def check_sb3_kwargs(cfg: Any, where: str, online: bool = False) -> None:
    """Raise ConfigError (one line, naming the key) for an ``sb3_kwargs`` entry that
    stable-baselines3's ``PPO`` does not accept or that hebbrun sets itself; also checks
    that ``tensorboard_log`` can work (the tensorboard package is installed)."""
    import importlib.util
    import inspect

    from stable_baselines3 import PPO

    from hebbrun.core.config import ConfigError, did_you_mean

    accepted = [name for name in inspect.signature(PPO.__init__).parameters if name != "self"]
    extra = _plain(_get_default(cfg, "sb3_kwargs", {})) or {}
    for key, value in extra.items():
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
    if _get_default(cfg, "tensorboard_log", None) and importlib.util.find_spec(
            "tensorboard") is None:
        raise ConfigError(f"{where}.tensorboard_log: needs the tensorboard package "
                          "(pip install 'hebbrun[tensorboard]')")


def _policy_kwargs(cfg: Any, continuous: bool = False) -> dict[str, Any]:
    import torch.nn as nn

    activation = {"relu": nn.ReLU, "tanh": nn.Tanh}[_get(cfg, "activation")]
    kwargs = {
        "net_arch": {"pi": list(_get(cfg, "net_arch_pi")), "vf": list(_get(cfg, "net_arch_vf"))},
        "activation_fn": activation,
        "ortho_init": bool(_get(cfg, "ortho_init")),
        "optimizer_kwargs": {"eps": float(_get(cfg, "adam_eps"))},
    }
    if continuous:
        kwargs["log_std_init"] = float(_get_default(cfg, "log_std_init", 0.0))
    extra = _plain(_get_default(cfg, "sb3_kwargs", {})) or {}
    kwargs.update(extra.get("policy_kwargs") or {})
    return kwargs


def _logger(cfg: Any, seed: int):
    """A logger that writes nothing, or SB3's TensorBoard output under ``tensorboard_log``
    (``<folder>/ppo_seed<seed>``)."""
    from stable_baselines3.common.logger import Logger, configure

    folder = _get_default(cfg, "tensorboard_log", None)
    if not folder:
        return Logger(folder=None, output_formats=[])
    return configure(str(Path(str(folder)) / f"ppo_seed{int(seed)}"), ["tensorboard"])


def make_model(env: Any, agent_cfg: Any, seed: int, learning_rate: Any, batch_size: int,
               **extra: Any) -> "PPO":
    """SB3's ``PPO`` of a :class:`PPOConfig` on ``env`` (a gymnasium env or VecEnv), with the
    config's ``sb3_kwargs`` and ``extra`` arguments, on the CPU, with its logger set."""
    import gymnasium.spaces as spaces
    from stable_baselines3 import PPO

    sb3 = {key: value for key, value in (_plain(_get_default(agent_cfg, "sb3_kwargs", {}))
                                         or {}).items() if key != "policy_kwargs"}
    continuous = isinstance(env.action_space, spaces.Box)
    model = PPO(
        "MlpPolicy",
        env,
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
        policy_kwargs=_policy_kwargs(agent_cfg, continuous),
        seed=seed,
        device="cpu",
        verbose=0,
        **sb3,
        **extra,
    )
    model.set_logger(_logger(agent_cfg, seed))
    return model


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

        self.model = make_model(self.vec_env, agent_cfg, self.seed, learning_rate, batch_size)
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
    """B seeds of PPO, each its own SB3 model. It takes no modulation.

    - On an env with a gymnasium factory (``EnvDeclaration.make_env``: cart-pole, the double
      pendulum) it learns in its own training loop (``learns: trainer``, :meth:`train` per
      seed), then acts with each seed's trained (or loaded) policy.
    - On an env without one (the car track) it learns online (``learns: online``) from the
      ticks a protocol drives, with the protocol's reward (``Feedback.reward``): SB3's
      rollout buffer and ``train()`` driven from outside (:mod:`hebbrun.agents.ppo_online`).

    :meth:`act` samples the policy where ``learning`` (noise from the seeds' counter-based
    streams) and takes its mode elsewhere; continuous actions are clipped to the env's
    action box (``EnvDeclaration.action_bounds``). The saved state is SB3's zip.
    """

    name = "ppo"
    config_class = PPOConfig
    artifact_suffix = ".zip"

    @classmethod
    def declaration(cls, cfg: Any, env: EnvDeclaration) -> LearnerDeclaration:
        if env.make_env is None:
            return LearnerDeclaration(observation_dims=None, action=env.action, action_dims=None,
                               learns="online", modulations=(UNMODULATED,),
                               env_features=("episode_reward",), uses_reward=True,
                               role="learns from the protocol's reward")
        return LearnerDeclaration(observation_dims=None, action=env.action, action_dims=None,
                           learns="trainer", modulations=(UNMODULATED,), env_features=("make_env",))

    @classmethod
    def check(cls, cfg: Any, env: EnvDeclaration, where: str) -> None:
        from hebbrun.core.config import ConfigError

        online = env.make_env is None
        check_sb3_kwargs(cfg, where, online)
        if not online:
            return
        if int(cfg.n_envs) != 1:
            raise ConfigError(f"{where}.n_envs: ppo learns online on env '{env.name}', from the "
                              f"protocol's one env per seed, so n_envs must be 1, got "
                              f"{int(cfg.n_envs)} (agent=ppo_car is set up for the car)")
        if str(cfg.lr_schedule) != "constant":
            raise ConfigError(f"{where}.lr_schedule: '{cfg.lr_schedule}' needs a step budget "
                              f"known in advance; learning online on env '{env.name}' there is "
                              "none (use constant)")

    def __init__(self, cfg: Any, modulation: Modulation, env: EnvDeclaration, batch_size: int,
                 rng: BatchRNG) -> None:
        self.cfg = cfg
        self.env = env
        self.rng = rng
        self.batch_size = B = int(batch_size)
        self.diverged = np.zeros(B, dtype=bool)
        self.trainers: list[PPOTrainer | None] = [None] * B
        self.models: list[Any] = [None] * B
        self.discrete = env.action == "discrete"
        self.online = env.make_env is None
        low, high = env.action_bounds or (-np.inf, np.inf)
        self.action_low, self.action_high = float(low), float(high)
        self._actions = (np.zeros(B, dtype=np.int64) if self.discrete
                         else np.zeros((B, env.action_dim)))
        self.online_seeds: list[Any] = [None] * B
        if self.online:
            self._build_online_models()

    def _spaces(self) -> tuple[gym.Space, gym.Space]:
        env = self.env
        observation = gym.spaces.Box(-np.inf, np.inf, (env.observation_dim,), np.float32)
        if self.discrete:
            return observation, gym.spaces.Discrete(env.action_dim)
        return observation, gym.spaces.Box(self.action_low, self.action_high, (env.action_dim,),
                                           np.float32)

    def _build_online_models(self) -> None:
        import torch
        from stable_baselines3.common.vec_env import DummyVecEnv

        from hebbrun.agents.ppo_online import OnlineSeed, ProtocolEnv, seeded_rollout_buffer_class

        torch.set_num_threads(int(self.cfg.threads))
        observation_space, action_space = self._spaces()
        n_steps = int(self.cfg.n_steps)
        for b in range(self.batch_size):
            seed = int(self.rng.keys[b] % np.uint64(2**31))
            venv = DummyVecEnv([lambda: ProtocolEnv(observation_space, action_space)])
            model = make_model(venv, self.cfg, seed, float(self.cfg.learning_rate),
                               min(int(self.cfg.batch_size), n_steps),
                               rollout_buffer_class=seeded_rollout_buffer_class(),
                               rollout_buffer_kwargs={"generator_seed": seed})
            model.policy.set_training_mode(False)
            self.models[b] = model
            self.online_seeds[b] = OnlineSeed(model, bool(self.cfg.tensorboard_log))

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

    # --- driven step by step (online learning on the car; acting anywhere) --------------

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Each seed's action: a sample of its policy where ``learning`` (stored for the
        online update), the mode elsewhere; continuous actions clipped to the env's box."""
        import torch

        from hebbrun.agents.ppo_online import sample_action

        learning = np.asarray(learning, dtype=bool)
        # one lockstep draw per tick for every seed (counter-based streams)
        noise = self.rng.random((1,)) if self.discrete else self.rng.normal((self.env.action_dim,))
        obs = torch.as_tensor(np.asarray(observation, dtype=np.float32))
        for b in range(self.batch_size):
            model = self._model(b)
            obs_b = obs[b:b + 1]
            online = self.online_seeds[b]
            if online is not None:
                if not learning[b]:
                    online.close_episode(obs_b)  # learning paused: a truncation
                online.train_if_full(obs_b)
            with torch.no_grad():
                distribution = model.policy.get_distribution(obs_b)
                if learning[b]:
                    action = sample_action(distribution, noise[b], self.discrete)
                    if online is not None:
                        value = model.policy.predict_values(obs_b)
                        log_prob = distribution.log_prob(action)
                        stored = action.numpy().reshape(1, -1)
                        online.pending = (obs_b.numpy(), stored, value, log_prob)
                else:
                    action = distribution.mode()
                    if online is not None:
                        online.pending = None
            self._actions[b] = action.numpy().reshape(self._actions[b].shape)
        if self.discrete:
            return self._actions
        return np.clip(self._actions, self.action_low, self.action_high)

    def observe(self, feedback: Feedback, learning: np.ndarray) -> None:
        """Online: store each learning seed's transition with the protocol's reward."""
        if not self.online:
            return
        if feedback.reward is None:
            raise RuntimeError("ppo learns online from Feedback.reward; the protocol passed none")
        after = feedback.after.observation
        for b, online in enumerate(self.online_seeds):
            if learning[b] and online.pending is not None:
                online.add(float(feedback.reward[b]), after[b])

    def end_episode(self, mask: np.ndarray | None = None) -> None:
        """Online: the masked seeds' episodes ended (a truncation, see ppo_online)."""
        if not self.online:
            return
        import torch

        mask = np.ones(self.batch_size, dtype=bool) if mask is None else np.asarray(mask, bool)
        for b in np.flatnonzero(mask):
            online = self.online_seeds[b]
            if online.open:
                online.close_episode(torch.as_tensor(online.next_observation))
            online.episode_start = True
            online.pending = None

    # --- state -------------------------------------------------------------------------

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

    def dump(self, index: int) -> bytes:
        """SB3's zip of seed ``index``'s model (without the online rollout-buffer class,
        so that SB3 loads it anywhere)."""
        from stable_baselines3.common.utils import get_schedule_fn

        model = self._model(index)
        schedule = model.learning_rate, model.lr_schedule
        if callable(model.learning_rate):  # a linear schedule's closure: saved as its last value
            model.learning_rate = float(model.policy.optimizer.param_groups[0]["lr"])
            model.lr_schedule = get_schedule_fn(model.learning_rate)
        buffer = io.BytesIO()
        try:
            model.save(buffer, exclude=["rollout_buffer_class", "rollout_buffer_kwargs"])
        finally:
            model.learning_rate, model.lr_schedule = schedule
        return buffer.getvalue()

    def load(self, index: int, path: str | Path) -> None:
        from stable_baselines3 import PPO

        from hebbrun.agents.ppo_online import OnlineSeed

        model = PPO.load(Path(path), device="cpu")
        model.set_logger(_logger({}, 0))
        model.policy.set_training_mode(False)
        self.models[index] = model
        if self.online:
            self.online_seeds[index] = OnlineSeed(model)
