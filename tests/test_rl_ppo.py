"""BatchedPPO (hebbrun.rl.ppo) against stable-baselines3's PPO, and its seeds' independence.

- equivalence with SB3 at S = 1: initial parameters (bit for bit at the same seed), the
  rollout's values / log-probabilities / truncation bootstrap / GAE, the losses, the clipped
  gradients of every minibatch step and the parameters after the update, on Pendulum-v1
  (continuous) and CartPole-v1 (discrete), with SB3's minibatch order set to ours;
- batch-size invariance: seeds run as one batch or each alone give bit-identical actions and
  states (with and without target_kl early stops);
- the building blocks: per-seed gradient clipping, GAE on a hand-computed rollout, clipping of
  continuous actions, the deterministic policy, Adam against torch.optim.Adam, state round trip.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from seed_batches import assert_seed_as_alone, same_bits
from stable_baselines3 import PPO
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnvWrapper

from hebbrun.core.rng import BatchRNG
from hebbrun.rl.batched_nets import (
    BatchedAdam,
    ParameterBank,
    batched_linear,
    clip_grad_norm_per_seed,
)
from hebbrun.rl.ppo import BatchedPPO, PPOHyperparameters, compute_gae

TOL = {"rtol": 1e-5, "atol": 1e-5}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def keys(n: int, offset: int = 0) -> np.ndarray:
    return (np.arange(n, dtype=np.uint64) + np.uint64(offset + 1)) * np.uint64(0x9E3779B1)


# --- SB3 side ---------------------------------------------------------------------------

class TransitionRecorder(VecEnvWrapper):
    """Keeps what SB3's collect_rollouts gets from the env before it edits the rewards."""

    def __init__(self, venv):
        super().__init__(venv)
        self.rewards, self.truncated, self.terminal = [], [], []

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self.rewards.append(rewards.copy())
        self.truncated.append(np.array([bool(d and i.get("TimeLimit.truncated", False))
                                        for d, i in zip(dones, infos)]))
        self.terminal.append(np.array([i.get("terminal_observation", np.zeros_like(o))
                                       for i, o in zip(infos, obs)], dtype=np.float32))
        return obs, rewards, dones, infos


def sb3_ppo(env_id: str, hp: PPOHyperparameters, seed: int) -> PPO:
    venv = TransitionRecorder(DummyVecEnv([lambda: gym.make(env_id)]))
    activation = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[hp.activation]
    model = PPO("MlpPolicy", venv, learning_rate=hp.learning_rate, n_steps=hp.n_steps,
                batch_size=hp.batch_size, n_epochs=hp.n_epochs, gamma=hp.gamma,
                gae_lambda=hp.gae_lambda, clip_range=hp.clip_range,
                clip_range_vf=hp.clip_range_vf, normalize_advantage=hp.normalize_advantage,
                ent_coef=hp.ent_coef, vf_coef=hp.vf_coef, max_grad_norm=hp.max_grad_norm,
                target_kl=hp.target_kl, seed=seed, device="cpu",
                policy_kwargs={"net_arch": {"pi": hp.net_arch_pi, "vf": hp.net_arch_vf},
                               "activation_fn": activation, "ortho_init": hp.ortho_init,
                               "log_std_init": hp.log_std_init,
                               "optimizer_kwargs": {"eps": hp.adam_eps}})
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def sb3_collect(model: PPO) -> None:
    _, callback = model._setup_learn(model.n_steps, callback=None)
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, model.n_steps)


def as_sb3_names(agent: BatchedPPO, flat: torch.Tensor) -> dict[str, torch.Tensor]:
    """A (1, P) tensor laid out like agent.params.flat -> SB3 parameter names."""
    parts = agent.params.split(flat)
    named = {}
    for name, module, _ in agent._sb3_layer_names():
        named[f"{module}.weight"] = parts[f"{name}.weight"][0].t()
        named[f"{module}.bias"] = parts[f"{name}.bias"][0]
    if "log_std" in parts:
        named["log_std"] = parts["log_std"][0]
    return named


def assert_close(ours, sb3, what: str) -> None:
    np.testing.assert_allclose(np.asarray(ours, dtype=np.float64),
                               np.asarray(sb3, dtype=np.float64), err_msg=what, **TOL)


def replay_sb3_rollout(agent: BatchedPPO, model: PPO, recorder: TransitionRecorder) -> None:
    """Feed SB3's rollout to the agent: SB3's observations and actions with the env's own
    rewards and truncations (the agent does its own bootstrap), checking values and
    log-probabilities step by step."""
    buffer = model.rollout_buffer
    for t in range(model.n_steps):
        obs = buffer.observations[t][None]
        actions = buffer.actions[t][None]
        if agent.discrete:
            actions = actions[..., 0].astype(np.int64)
        values, log_probs, _ = agent.evaluate(obs, actions)
        assert_close(values, buffer.values[t][None], f"value at step {t}")
        assert_close(log_probs, buffer.log_probs[t][None], f"log-prob at step {t}")
        agent.store(obs, actions, recorder.rewards[t][None], buffer.episode_starts[t][None],
                    values, log_probs, recorder.truncated[t][None], recorder.terminal[t][None])


def sb3_train_recording(model: PPO, orders: np.ndarray, monkeypatch) -> list[dict]:
    """SB3's train() with the minibatch orders `orders` (n_epochs, N); returns the clipped
    gradients of every optimizer step."""
    epochs = iter(orders)
    monkeypatch.setattr(np.random, "permutation", lambda n: next(epochs).copy())
    optimizer = model.policy.optimizer
    original_step = optimizer.step
    steps = []

    def recording_step(*args, **kwargs):
        steps.append({name: p.grad.detach().clone()
                      for name, p in model.policy.named_parameters()})
        return original_step(*args, **kwargs)

    monkeypatch.setattr(optimizer, "step", recording_step)
    model.train()
    monkeypatch.undo()
    return steps


def check_against_sb3(env_id: str, hp: PPOHyperparameters, monkeypatch) -> dict:
    seed = 5
    model = sb3_ppo(env_id, hp, seed)
    env = model.env
    agent = BatchedPPO(env.observation_space.shape[0], env.action_space, hp,
                       BatchRNG(keys(1)), [seed])
    # same initial parameters, drawn from the same seed
    for name, value in model.policy.state_dict().items():
        assert torch.equal(agent.sb3_policy_state(0)[name], value), name

    sb3_collect(model)
    replay_sb3_rollout(agent, model, env)
    buffer = model.rollout_buffer
    assert_close(agent.rollout.rewards[0], buffer.rewards, "rewards with truncation bootstrap")
    last_obs, last_dones = model._last_obs[None], model._last_episode_starts[None]
    advantages, returns = compute_gae(agent.rollout.rewards, agent.rollout.values,
                                      agent.rollout.episode_starts,
                                      agent.predict_values(last_obs), last_dones, hp.gamma,
                                      hp.gae_lambda)
    assert_close(advantages[0], buffer.advantages, "GAE advantages")
    assert_close(returns[0], buffer.returns, "returns")

    # the update, SB3's minibatch order set to ours (one draw of the seed's stream)
    twin = BatchRNG(keys(1))
    twin.counter = agent.rng.counter
    orders = np.argsort(twin.random((hp.n_epochs, hp.n_steps)), axis=-1, kind="stable")[0]
    ours_steps = []
    original_step = agent.optimizer.step

    def recording_step(grad, lr, active=None):
        ours_steps.append(as_sb3_names(agent, grad.clone()))
        return original_step(grad, lr, active)

    agent.optimizer.step = recording_step
    stats = agent.update(last_obs, last_dones)
    sb3_steps = sb3_train_recording(model, orders, monkeypatch)

    assert len(ours_steps) == len(sb3_steps) == stats["n_minibatch_steps"][0]
    for k, (ours, sb3) in enumerate(zip(ours_steps, sb3_steps)):
        for name in sb3:
            assert_close(ours[name], sb3[name], f"gradient {name} at step {k}")
    logged = model.logger.name_to_value
    for ours_name, sb3_name in [("pg_loss", "policy_gradient_loss"),
                                ("value_loss", "value_loss"), ("entropy_loss", "entropy_loss"),
                                ("approx_kl", "approx_kl"), ("clip_fraction", "clip_fraction"),
                                ("loss", "loss"), ("explained_variance", "explained_variance")]:
        assert_close(stats[ours_name][0], logged[f"train/{sb3_name}"], ours_name)
    for name, value in model.policy.state_dict().items():
        assert_close(agent.sb3_policy_state(0)[name], value, f"parameter {name} after update")
    return stats


def test_continuous_one_minibatch_equals_sb3(monkeypatch):
    """Pendulum-v1 (truncated at step 200 inside the 256-step rollout), one minibatch."""
    hp = PPOHyperparameters(n_steps=256, batch_size=256, n_epochs=1, learning_rate=1e-3,
                            log_std_init=-0.5, ent_coef=0.01)
    check_against_sb3("Pendulum-v1", hp, monkeypatch)


def test_continuous_minibatches_equal_sb3(monkeypatch):
    """Pendulum-v1, 4 minibatches x 3 epochs in our order, value clipping, relu, no ortho."""
    hp = PPOHyperparameters(n_steps=256, batch_size=64, n_epochs=3, learning_rate=1e-3,
                            clip_range_vf=0.5, activation="relu", ortho_init=False,
                            net_arch_pi=[32, 16], net_arch_vf=[24], max_grad_norm=1.0)
    stats = check_against_sb3("Pendulum-v1", hp, monkeypatch)
    assert stats["n_minibatch_steps"][0] == 12


def test_target_kl_stops_where_sb3_stops(monkeypatch):
    hp = PPOHyperparameters(n_steps=256, batch_size=32, n_epochs=4, learning_rate=3e-3,
                            target_kl=0.002, log_std_init=-1.0)
    stats = check_against_sb3("Pendulum-v1", hp, monkeypatch)
    assert 0 < stats["n_minibatch_steps"][0] < 32  # stopped early


def test_discrete_equals_sb3(monkeypatch):
    """CartPole-v1; max_grad_norm above every gradient norm: the unclipped path."""
    hp = PPOHyperparameters(n_steps=128, batch_size=32, n_epochs=2, learning_rate=1e-3,
                            ent_coef=0.01, max_grad_norm=1e4)
    stats = check_against_sb3("CartPole-v1", hp, monkeypatch)
    assert np.all(stats["grad_norm"] < hp.max_grad_norm)


def test_act_samples_sb3_distribution_with_stream_noise():
    """act(): SB3's policy mean/std/value at the same observation and our stream's noise."""
    env = gym.make("Pendulum-v1")
    hp = PPOHyperparameters(n_steps=8, batch_size=8, log_std_init=-0.3)
    model = sb3_ppo("Pendulum-v1", hp, seed=2)
    agent = BatchedPPO(3, env.action_space, hp, BatchRNG(keys(1)), [2], n_envs=2)
    obs = np.array([[[0.3, -0.9, 1.5], [-1.0, 0.1, -4.0]]], dtype=np.float32)
    twin = BatchRNG(keys(1))
    actions, values, log_probs = agent.act(obs)
    noise = twin.normal((hp.n_steps, 2, 1)).astype(np.float32)[0, 0]  # the block's first row
    with torch.no_grad():
        dist = model.policy.get_distribution(torch.from_numpy(obs[0]))
        sb3_values = model.policy.predict_values(torch.from_numpy(obs[0]))[:, 0]
        mean, std = dist.distribution.mean, dist.distribution.stddev
        sb3_actions = mean + torch.from_numpy(noise) * std
        sb3_log_probs = dist.log_prob(torch.from_numpy(actions[0]))
    assert_close(actions[0], sb3_actions, "actions")
    assert_close(values[0], sb3_values, "values")
    assert_close(log_probs[0], sb3_log_probs, "log-probabilities")


# --- independence and batch-size invariance -----------------------------------------------

class ToyTask:
    """S independent copies of a small noisy linear system, n_envs per seed: reward
    -|x|^2 - 0.1 |a|^2, terminated when |x|_inf > 2.5, truncated every `horizon` steps."""

    def __init__(self, env_keys: np.ndarray, n_envs: int, obs_dim: int, discrete: bool,
                 horizon: int = 13) -> None:
        self.rng = BatchRNG(env_keys)
        self.n_envs, self.obs_dim, self.discrete, self.horizon = n_envs, obs_dim, discrete, horizon
        self.x = 0.5 * self.rng.normal((n_envs, obs_dim))
        self.t = np.zeros((len(env_keys), n_envs), dtype=np.int64)

    def step(self, actions: np.ndarray):
        if self.discrete:
            push = (actions.astype(np.float64) - 1.0)[..., None] * np.eye(self.obs_dim)[0]
            cost = 0.1 * np.abs(actions - 1.0)
        else:
            push = np.zeros_like(self.x)
            push[..., :actions.shape[-1]] = actions
            cost = 0.1 * (actions.astype(np.float64) ** 2).sum(-1)
        noise = self.rng.normal((self.n_envs, self.obs_dim))
        x = 0.9 * self.x + 0.3 * push + 0.2 * noise
        self.t += 1
        rewards = -(x ** 2).sum(-1) - cost
        terminated = np.abs(x).max(-1) > 2.5
        truncated = (self.t % self.horizon == 0) & ~terminated
        done = terminated | truncated
        fresh = 0.5 * self.rng.normal((self.n_envs, self.obs_dim))  # lockstep draw
        terminal = x.astype(np.float32)
        self.x = np.where(done[..., None], fresh, x)
        return self.x.astype(np.float32), rewards, terminated, truncated, terminal


def run_ppo(seeds: list[int], hp: PPOHyperparameters, discrete: bool, ticks: int,
            n_envs: int = 2, obs_dim: int = 4, action_dim: int = 2, frozen=None):
    """Seeds `seeds` (indices into one key/init-seed table) trained as one batch.
    ``frozen``: (update number, seed) -> whether the seed sits that update out."""
    all_keys, env_keys = keys(8), keys(8, offset=100)
    space = (gym.spaces.Discrete(3) if discrete
             else gym.spaces.Box(-0.5, 0.5, (action_dim,), np.float32))
    agent = BatchedPPO(obs_dim, space, hp, BatchRNG(all_keys[seeds]),
                       [1000 + s for s in seeds], n_envs=n_envs)
    task = ToyTask(env_keys[seeds], n_envs, obs_dim, discrete)
    obs = task.x.astype(np.float32)
    starts = np.ones((len(seeds), n_envs), dtype=bool)
    history, stats = [], []
    for _ in range(ticks):
        actions, values, log_probs = agent.act(obs)
        history.append(actions)
        next_obs, rewards, terminated, truncated, terminal = task.step(agent.env_actions(actions))
        agent.store(obs, actions, rewards, starts, values, log_probs, truncated, terminal)
        starts = terminated | truncated
        obs = next_obs
        if agent.rollout_full:
            mask = None if frozen is None else np.array([frozen(len(stats), s) for s in seeds])
            stats.append(agent.update(obs, starts, frozen=mask))
    return agent, np.stack(history, axis=1), stats


@pytest.mark.parametrize("discrete, target_kl",
                         [(False, None), (False, 0.003), (True, None), (True, 0.001)])
def test_batch_size_invariance(discrete, target_kl):
    """Seeds 0..4 in one batch and each alone: bit-identical actions, parameters, Adam state,
    rollout and statistics (target_kl stops the seeds at different minibatches)."""
    hp = PPOHyperparameters(n_steps=24, batch_size=12, n_epochs=3, learning_rate=3e-3,
                            target_kl=target_kl, net_arch_pi=[16, 16], net_arch_vf=[16, 16],
                            ent_coef=0.01)
    ticks = 3 * 24 + 5
    batch, batch_actions, batch_stats = run_ppo([0, 1, 2, 3, 4], hp, discrete, ticks)
    state = batch.state_dict()
    steps_taken = set()
    for s in range(5):
        alone, alone_actions, alone_stats = run_ppo([s], hp, discrete, ticks)
        assert_seed_as_alone(s, (state, batch_actions, batch_stats),
                             (alone.state_dict(), alone_actions, alone_stats))
        steps_taken.update(int(stats["n_minibatch_steps"][0]) for stats in alone_stats)
    if target_kl is not None:
        assert len(steps_taken) > 1, "target_kl should stop seeds at different steps"


@pytest.mark.parametrize("discrete, net_arch_vf", [(False, [16, 16]), (True, [8])])
def test_frozen_seeds_cost_nothing_and_the_others_keep_their_bits(discrete, net_arch_vf):
    """Updates of some seeds only (a workspace of the learning seeds, rebuilt as their number
    changes): each seed gets the bits it gets alone with the same schedule, statistics and
    all; a frozen seed keeps its parameters, Adam state and step count, takes no minibatch
    step and reports NaN losses."""
    hp = PPOHyperparameters(n_steps=12, batch_size=6, n_epochs=2, learning_rate=3e-3,
                            net_arch_pi=[16, 16], net_arch_vf=net_arch_vf, ent_coef=0.01)

    def frozen(update: int, seed: int) -> bool:  # 5, 4, 2 and 0 seeds learning at times
        return {1: update in (1, 2, 5), 2: update in (2, 3, 5), 4: update in (2, 5)}.get(
            seed, update == 5)

    ticks, seeds = 6 * 12 + 1, [0, 1, 2, 3, 4]
    batch, batch_actions, batch_stats = run_ppo(seeds, hp, discrete, ticks, frozen=frozen)
    assert batch.nets.fused == (net_arch_vf == [16, 16])
    held = [np.array([frozen(u, s) for s in seeds]) for u in range(len(batch_stats))]
    assert [int(h.sum()) for h in held] == [0, 1, 3, 1, 0, 5]
    for stats, mask in zip(batch_stats, held):
        assert np.all(np.isnan(stats["pg_loss"][mask]))
        assert not np.any(np.isnan(stats["pg_loss"][~mask]))
        assert np.all(stats["n_minibatch_steps"][mask] == 0)
        assert np.all(stats["n_minibatch_steps"][~mask] == 8)  # 24 samples / 6 x 2 epochs
    state = batch.state_dict()
    for s in seeds:
        alone, alone_actions, alone_stats = run_ppo([s], hp, discrete, ticks,
                                                    frozen=lambda u, _s, s=s: frozen(u, s))
        assert_seed_as_alone(s, (state, batch_actions, batch_stats),
                             (alone.state_dict(), alone_actions, alone_stats))


@pytest.mark.parametrize("discrete, action_dim, net_arch_vf, n_envs", [
    (False, 1, [16, 16], 1),  # the car's layout: fused networks, one-column heads
    (False, 1, [8], 2),  # separate actor and critic, one action
    (False, 2, [12, 8], 1),  # separate, two actions
    (True, 3, [8], 2),  # separate, discrete
])
def test_batch_size_invariance_layouts(discrete, action_dim, net_arch_vf, n_envs):
    """As above for the other parameter layouts (see hebbrun.rl.actor_critic): seeds alone and
    in a batch of 5 end with the same bytes, clipped value loss and all."""
    hp = PPOHyperparameters(n_steps=24, batch_size=8, n_epochs=2, learning_rate=3e-3,
                            net_arch_pi=[16, 16], net_arch_vf=net_arch_vf, ent_coef=0.01,
                            clip_range_vf=0.3)
    ticks = 2 * 24 + 3
    batch, batch_actions, batch_stats = run_ppo([0, 1, 2, 3, 4], hp, discrete, ticks,
                                                n_envs=n_envs, action_dim=action_dim)
    assert batch.nets.fused == (net_arch_vf == [16, 16])
    state = batch.state_dict()
    for s in (0, 3):
        alone, alone_actions, alone_stats = run_ppo([s], hp, discrete, ticks, n_envs=n_envs,
                                                    action_dim=action_dim)
        assert_seed_as_alone(s, (state, batch_actions, batch_stats),
                             (alone.state_dict(), alone_actions, alone_stats))


@pytest.mark.parametrize("shape", [(1, 11, 64), (64, 11, 64), (64, 64, 64), (64, 64, 1),
                                   (1, 64, 1), (64, 64, 2), (1, 64, 2), (7, 3, 5)])
def test_batched_linear_bits_do_not_depend_on_batch(shape):
    """Forward and backward of a batched linear layer: seed s's bits at S = 1, 3 and 20."""
    n, n_in, n_out = shape
    generator = torch.Generator().manual_seed(n * 1000 + n_in * 10 + n_out)
    x = torch.randn(20, n, n_in, generator=generator)
    w = torch.randn(20, n_in, n_out, generator=generator)
    b = torch.randn(20, n_out, generator=generator)
    g = torch.randn(20, n, n_out, generator=generator)

    def run(rows):
        xs, ws, bs = (t[rows].clone().requires_grad_(True) for t in (x, w, b))
        y = batched_linear(xs, ws, bs)
        grads = torch.autograd.grad((y * g[rows]).sum(), [xs, ws, bs])
        return [y.detach(), *grads]

    full = run(slice(0, 20))
    for s in (0, 7, 19):
        for rows in (slice(s, s + 1), slice(max(s - 2, 0), max(s - 2, 0) + 3)):
            part = run(rows)
            offset = s - rows.start
            for a, c in zip(full, part):
                assert torch.equal(a[s], c[offset])


# --- building blocks ------------------------------------------------------------------------

def test_gradient_clipping_is_per_seed():
    """A seed with a huge gradient is clipped to max_norm; its batch-mates are untouched
    (below the limit) or clipped by their own norm, as clip_grad_norm_ would do alone."""
    generator = torch.Generator().manual_seed(0)
    grad = torch.randn(3, 50, generator=generator) * torch.tensor([[0.01], [1e6], [1.0]])
    expected = []
    for s in range(3):
        p = torch.zeros(50, requires_grad=True)
        p.grad = grad[s].clone()
        torch.nn.utils.clip_grad_norm_([p], 0.5)
        expected.append(p.grad)
    norms = clip_grad_norm_per_seed(grad, 0.5)
    assert torch.equal(grad[0], expected[0])  # 0.07 < 0.5: unchanged
    torch.testing.assert_close(grad[1], expected[1], rtol=1e-6, atol=0)
    torch.testing.assert_close(grad[2], expected[2], rtol=1e-6, atol=0)
    assert math.isclose(float(torch.linalg.vector_norm(grad[1])), 0.5, rel_tol=1e-5)
    assert norms[1] > 1e6


def test_huge_loss_seed_does_not_change_its_batch_mates():
    """Seed 1's rewards are 1e6 times larger: its clipped step, not the batch's, shrinks."""
    hp = PPOHyperparameters(n_steps=16, batch_size=8, n_epochs=2, net_arch_pi=[8],
                            net_arch_vf=[8], max_grad_norm=0.5)
    space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def trained(seed_keys, init_seeds, scales):
        agent = BatchedPPO(2, space, hp, BatchRNG(seed_keys), init_seeds)
        obs_rng = BatchRNG(seed_keys + np.uint64(12345))
        for _ in range(hp.n_steps):
            obs = obs_rng.normal((1, 2)).astype(np.float32)
            actions, values, log_probs = agent.act(obs)
            rewards = scales[:, None] * (1.0 + obs[..., 0])
            agent.store(obs, actions, rewards, np.zeros((len(scales), 1)), values, log_probs)
        stats = agent.update(obs_rng.normal((1, 2)), np.zeros((len(scales), 1), bool))
        return agent.state_dict(), stats

    k = keys(2)
    batch, stats = trained(k, [1, 2], np.array([1.0, 1e6]))
    alone, _ = trained(k[:1], [1], np.array([1.0]))
    for name, value in alone.items():
        assert same_bits(batch[name][0], value[0]), name
    assert stats["grad_norm"][1] > 1e3 * stats["grad_norm"][0]


def test_gae_hand_computed():
    """Three steps: termination after step 1, truncation at step 2 (bootstrapped with
    V(terminal) = 2 through store()), against the numbers by hand and SB3's RolloutBuffer."""
    from stable_baselines3.common.buffers import RolloutBuffer

    gamma, lam = 0.9, 0.8
    hp = PPOHyperparameters(n_steps=3, batch_size=3, gamma=gamma, gae_lambda=lam,
                            net_arch_pi=[4], net_arch_vf=[4])
    agent = BatchedPPO(2, gym.spaces.Box(-1, 1, (1,), np.float32), hp, BatchRNG(keys(1)), [0])
    with torch.no_grad():  # V(obs) = 2 everywhere: the critic's head outputs its bias
        agent.params["critic.1.weight"].zero_()
        agent.params["critic.1.bias"].fill_(2.0)
    rewards, values = [1.0, 2.0, 3.0], [0.5, 0.25, 1.0]
    starts, truncated = [True, False, True], [False, False, True]
    obs = np.zeros((1, 1, 2), np.float32)
    for t in range(3):
        agent.store(obs, np.zeros((1, 1, 1)), [[rewards[t]]], [[starts[t]]], [[values[t]]],
                    [[0.0]], np.array([[truncated[t]]]), obs)
    assert agent.rollout.rewards[0, 2, 0] == pytest.approx(3.0 + gamma * 2.0)
    advantages, returns = compute_gae(agent.rollout.rewards, agent.rollout.values,
                                      agent.rollout.episode_starts, np.array([[7.0]]),
                                      np.array([[True]]), gamma, lam)
    # t2: the episode ended (truncation, bootstrapped in the reward): 3 + 0.9*2 - 1
    # t1: terminated: 2 - 0.25; t0: 1 + 0.9*0.25 - 0.5 + 0.9*0.8*1.75
    expected = np.array([0.725 + 0.72 * 1.75, 1.75, 3.8])
    np.testing.assert_allclose(advantages[0, :, 0], expected, rtol=1e-6)
    np.testing.assert_allclose(returns[0, :, 0], expected + values, rtol=1e-6)

    buffer = RolloutBuffer(3, gym.spaces.Box(-1, 1, (2,)), gym.spaces.Box(-1, 1, (1,)),
                           gamma=gamma, gae_lambda=lam)
    for t in range(3):
        buffer.add(obs[0], np.zeros((1, 1)), agent.rollout.rewards[0, t], np.array([starts[t]]),
                   torch.tensor([[values[t]]]), torch.tensor([0.0]))
    buffer.compute_returns_and_advantage(torch.tensor([[7.0]]), np.array([True]))
    assert np.array_equal(advantages[0], buffer.advantages)
    assert np.array_equal(returns[0], buffer.returns)
    # not done after the last step: it bootstraps with last_values
    advantages, _ = compute_gae(agent.rollout.rewards, agent.rollout.values,
                                agent.rollout.episode_starts, np.array([[7.0]]),
                                np.array([[False]]), gamma, lam)
    assert advantages[0, 2, 0] == pytest.approx(3.0 + gamma * 2.0 + gamma * 7.0 - 1.0)


def test_continuous_actions_clipped_for_env_only():
    """Stored actions and log-probabilities are the unclipped sample; the env gets the
    sample clipped to the box; the deterministic policy is the clipped mean."""
    hp = PPOHyperparameters(n_steps=4, log_std_init=1.5, net_arch_pi=[8], net_arch_vf=[8])
    space = gym.spaces.Box(np.array([-0.2, 0.0], np.float32), np.array([0.2, 1.0], np.float32))
    agent = BatchedPPO(3, space, hp, BatchRNG(keys(2)), [0, 1], n_envs=5)
    with torch.no_grad():  # mean action (0.5, 2.0) whatever the observation
        agent.params["actor.1.weight"].zero_()
        agent.params["actor.1.bias"].copy_(torch.tensor([0.5, 2.0]))
    obs = np.random.default_rng(0).normal(size=(2, 5, 3)).astype(np.float32)
    actions, values, log_probs = agent.act(obs)
    env_actions = agent.env_actions(actions)
    assert np.any(actions != env_actions)  # std e^1.5: samples outside the box
    assert np.array_equal(env_actions, np.clip(actions, space.low, space.high))
    _, sampled_log_probs, _ = agent.evaluate(obs, actions)
    np.testing.assert_allclose(log_probs, sampled_log_probs, rtol=1e-6, atol=1e-6)
    _, clipped_log_probs, _ = agent.evaluate(obs, env_actions)
    assert not np.allclose(log_probs, clipped_log_probs)
    mean, _, _ = agent.act(obs, deterministic=True)
    assert np.allclose(mean, [0.5, 2.0])
    for s in range(2):
        policy = agent.policy(s)
        assert np.array_equal(policy(obs[s]), np.clip(mean[s], space.low, space.high))
        assert np.array_equal(policy(obs[s, 0]), np.array([0.2, 1.0], np.float32))


def test_deterministic_policy_matches_act():
    """policy(s) is seed s's deterministic act (continuous: the clipped mean; discrete: the
    most probable action), and a snapshot that later updates do not change."""
    for discrete in (False, True):
        hp = PPOHyperparameters(n_steps=6, batch_size=6, n_epochs=1, learning_rate=0.1,
                                net_arch_pi=[8], net_arch_vf=[8])
        agent, _, _ = run_ppo([0, 1, 2], hp, discrete, ticks=7, n_envs=1)
        obs = np.random.default_rng(1).normal(size=(3, 1, 4)).astype(np.float32)
        actions, _, _ = agent.act(obs, deterministic=True)
        expected = agent.env_actions(actions)
        policies = [agent.policy(s) for s in range(3)]
        for s in range(3):
            assert np.array_equal(policies[s](obs[s]), expected[s])
        if not discrete:
            mean = agent.actor(torch.from_numpy(obs)).detach().numpy()
            assert np.array_equal(expected, np.clip(mean, -0.5, 0.5))
        with torch.no_grad():
            agent.params.flat.add_(1.0)
        assert all(np.array_equal(policies[s](obs[s]), expected[s]) for s in range(3))


@pytest.mark.parametrize("width", [4, 40])
def test_batched_adam_equals_torch_adam_and_masks_seeds(width):
    """Per seed: torch.optim.Adam(fused=True) bit for bit, torch's default Adam (SB3's) to
    float rounding; a masked seed keeps its parameters, moments and step count. Rows of 16
    floats (one kernel call per seed) and of 128 (one call for all seeds while they step
    together, then per seed)."""
    generator = torch.Generator().manual_seed(3)
    bank = ParameterBank(2, {"w": (3, width), "b": (4 if width == 4 else 8,)})
    size = bank.size
    assert size in (16, 128)
    with torch.no_grad():
        bank.flat.copy_(torch.randn(2, size, generator=generator))
    fused = [bank.flat[s].clone().requires_grad_(True) for s in range(2)]
    default = [bank.flat[s].clone().requires_grad_(True) for s in range(2)]
    optimizers = ([torch.optim.Adam([p], lr=1e-2, eps=1e-5, fused=True) for p in fused]
                  + [torch.optim.Adam([p], lr=1e-2, eps=1e-5) for p in default])
    adam = BatchedAdam(bank.flat, eps=1e-5)
    for k in range(5):
        grad = torch.randn(2, size, generator=generator)
        active = np.array([True, k < 2])  # seed 1 stops after two steps
        adam.step(grad.clone(), 1e-2, active)
        for s in range(2):
            if active[s]:
                for p, optimizer in ((fused[s], optimizers[s]), (default[s], optimizers[2 + s])):
                    p.grad = grad[s].clone()
                    optimizer.step()
    for s in range(2):
        assert torch.equal(bank.flat[s], fused[s].detach())
        torch.testing.assert_close(bank.flat[s], default[s].detach(), rtol=1e-6, atol=1e-7)
        state = optimizers[s].state[fused[s]]
        assert torch.equal(adam.exp_avg[s], state["exp_avg"])
        assert torch.equal(adam.exp_avg_sq[s], state["exp_avg_sq"])
    assert list(adam.steps) == [5, 2]


def test_state_dict_round_trip_continues_identically():
    """A fresh agent loading state_dict() (plain arrays) mid-rollout continues bit for bit."""
    hp = PPOHyperparameters(n_steps=10, batch_size=5, n_epochs=2, net_arch_pi=[8],
                            net_arch_vf=[8])
    agent, _, _ = run_ppo([0, 1], hp, False, ticks=14)
    state = agent.state_dict()
    assert all(isinstance(v, np.ndarray) and v.shape[0] == 2 for v in state.values())
    clone = BatchedPPO(4, gym.spaces.Box(-0.5, 0.5, (2,), np.float32), hp,
                       BatchRNG(agent.rng.keys), [7, 8], n_envs=2)
    clone.load_state_dict(state)
    clone.rng.counter = agent.rng.counter
    obs = np.random.default_rng(2).normal(size=(2, 2, 4)).astype(np.float32)
    for _ in range(6):
        a1, v1, l1 = agent.act(obs)
        a2, v2, l2 = clone.act(obs)
        assert np.array_equal(a1, a2) and np.array_equal(v1, v2) and np.array_equal(l1, l2)
        for x in (agent, clone):
            x.store(obs, a1, np.ones((2, 2)), np.zeros((2, 2)), v1, l1)
    agent.update(obs, np.zeros((2, 2), bool))
    clone.update(obs, np.zeros((2, 2), bool))
    for name, value in agent.state_dict().items():
        assert np.array_equal(clone.state_dict()[name], value), name


def test_to_sb3_round_trip_and_linear_schedule():
    """A trained seed written into an SB3 model predicts as policy(s); load_sb3 reads it
    back bit for bit; the linear learning-rate schedule falls to its final fraction."""
    hp = PPOHyperparameters(n_steps=8, batch_size=8, n_epochs=2, learning_rate=1e-2,
                            lr_schedule="linear", lr_final_fraction=0.1,
                            schedule_timesteps=32, net_arch_pi=[8], net_arch_vf=[8])
    agent, _, stats = run_ppo([0, 1], hp, False, ticks=40, n_envs=2)
    assert [float(s["learning_rate"][0]) for s in stats] == pytest.approx(
        [1e-2 - 0.9e-2 * min(1.0, t / 32) for t in (16, 32, 48, 64, 80)])
    space = gym.spaces.Box(-0.5, 0.5, (2,), np.float32)
    model = PPO("MlpPolicy", DummyVecEnv([lambda: _SpacesEnv(4, space)]), n_steps=8,
                batch_size=8, device="cpu", policy_kwargs={
                    "net_arch": {"pi": [8], "vf": [8]}, "activation_fn": torch.nn.Tanh})
    agent.to_sb3(1, model)
    obs = np.random.default_rng(3).normal(size=(5, 4)).astype(np.float32)
    sb3_actions, _ = model.predict(obs, deterministic=True)
    assert_close(agent.policy(1)(obs), sb3_actions, "SB3's predict after to_sb3")
    fresh = BatchedPPO(4, space, hp, BatchRNG(keys(1)), [99])
    fresh.load_sb3([model])
    for name, value in fresh.params.numpy_state().items():
        assert np.array_equal(value[0], agent.params.numpy_state()[name][1]), name


class _SpacesEnv(gym.Env):
    """Only the spaces, for building an SB3 model."""

    def __init__(self, observation_dim: int, action_space: gym.Space) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (observation_dim,),
                                                np.float32)
        self.action_space = action_space

    def reset(self, *, seed=None, options=None):
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action):
        return np.zeros(self.observation_space.shape, np.float32), 0.0, False, False, {}
