"""BatchedSAC (hebbrun.rl.sac) against stable-baselines3's SAC, and its seeds' independence.

- equivalence with SB3 at S = 1: initial parameters (bit for bit at the same seed), then on
  the same replay contents, minibatches and actor noise: critic, actor and entropy-coefficient
  losses, gradients, parameters, target parameters and log alpha after two gradient steps;
  acting (sampled and deterministic) from the same observation and noise;
- batch-size invariance: seeds run as one batch or each alone give bit-identical actions and
  states (warm-up, replay wrap-around, terminations and truncations);
- action rescaling, the deterministic policy, the state round trip.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from seed_batches import assert_seed_as_alone
from stable_baselines3 import SAC
from stable_baselines3.common.logger import Logger

from hebbrun.core.rng import BatchRNG
from hebbrun.rl.sac import BatchedSAC, SACHyperparameters

TOL = {"rtol": 1e-5, "atol": 1e-5}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def keys(n: int, offset: int = 0) -> np.ndarray:
    return (np.arange(n, dtype=np.uint64) + np.uint64(offset + 1)) * np.uint64(0x9E3779B1)


def assert_close(ours, sb3, what: str) -> None:
    np.testing.assert_allclose(np.asarray(ours, dtype=np.float64),
                               np.asarray(sb3, dtype=np.float64), err_msg=what, **TOL)


def sb3_sac(hp: SACHyperparameters, seed: int) -> SAC:
    activation = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[hp.activation]
    model = SAC("MlpPolicy", gym.make("Pendulum-v1"), learning_rate=hp.learning_rate,
                buffer_size=hp.buffer_size, learning_starts=hp.learning_starts,
                batch_size=hp.batch_size, tau=hp.tau, gamma=hp.gamma, ent_coef=hp.ent_coef,
                target_update_interval=hp.target_update_interval, seed=seed, device="cpu",
                policy_kwargs={"net_arch": hp.net_arch, "activation_fn": activation})
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def fill_both(model: SAC, agent: BatchedSAC, n: int) -> None:
    """The same n transitions (some terminated) into SB3's buffer and the agent's."""
    rng = np.random.default_rng(4)
    for _ in range(n):
        obs = rng.normal(size=(1, 3)).astype(np.float32)
        next_obs = rng.normal(size=(1, 3)).astype(np.float32)
        action = rng.uniform(-1, 1, size=(1, 1)).astype(np.float32)
        reward = rng.normal(size=1).astype(np.float32)
        done = rng.random(1) < 0.1
        model.replay_buffer.add(obs, next_obs, action, reward, done, [{}])
        agent.store(obs[None], action[None], reward[None], next_obs[None], done[None])


def record_steps(monkeypatch, optimizers: dict, params: dict, records: dict) -> None:
    """Record each optimizer's gradients (by parameter name) before every step."""
    for name, optimizer in optimizers.items():
        original = optimizer.step

        def recording(*args, _name=name, _original=original, **kwargs):
            records.setdefault(_name, []).append(
                {key: p.grad.detach().clone() for key, p in params[_name]().items()})
            return _original(*args, **kwargs)

        monkeypatch.setattr(optimizer, "step", recording)


@pytest.mark.parametrize("ent_coef, activation", [("auto", "relu"), ("auto_0.3", "tanh"),
                                                  (0.2, "relu")])
def test_gradient_steps_equal_sb3(monkeypatch, ent_coef, activation):
    hp = SACHyperparameters(net_arch=[32, 32], batch_size=16, buffer_size=200,
                            learning_starts=0, learning_rate=3e-3, tau=0.05,
                            ent_coef=ent_coef, activation=activation)
    seed = 11
    model = sb3_sac(hp, seed)
    agent = BatchedSAC(3, model.action_space, hp, BatchRNG(keys(1)), [seed])
    sb3_state = model.policy.state_dict()
    ours_state = agent.sb3_policy_state(0)
    assert sorted(ours_state) == sorted(sb3_state)
    for name, value in sb3_state.items():  # same initial parameters from the same seed
        assert torch.equal(ours_state[name], value), name

    with torch.no_grad():  # let the critics cross, so that min(Q0, Q1) takes both
        for critic in (model.critic, model.critic_target):
            critic.qf1[-1].bias.copy_(critic.qf0[-1].bias)
    agent.load_sb3([model])
    fill_both(model, agent, 60)
    replay = agent.replay
    q = agent._q_values(agent.critic, torch.from_numpy(replay.observations[:, :60, 0]),
                        torch.from_numpy(replay.actions[:, :60, 0]))
    assert 0.05 < float((q[:, 0] < q[:, 1]).float().mean()) < 0.95
    steps = 2
    # the minibatches and the actor noise the agent will draw (see the module docstring)
    twin = BatchRNG(keys(1))
    twin.counter = agent.rng.counter
    uniforms = twin.random((agent.BLOCK_ROWS, hp.batch_size))[0]
    noise = twin.normal((agent.BLOCK_ROWS, 2, hp.batch_size, 1)).astype(np.float32)[0]
    indices = iter(np.minimum((uniforms[:steps] * 60).astype(np.int64), 59))
    monkeypatch.setattr(model.replay_buffer, "sample",
                        lambda batch_size, env=None: model.replay_buffer._get_samples(
                            next(indices), env=env))
    draws = iter([torch.from_numpy(noise[k, j]) for k in range(steps) for j in range(2)])
    monkeypatch.setattr(torch.distributions.Normal, "rsample",
                        lambda self, sample_shape=(): self.loc + next(draws) * self.scale)
    sb3_grads: dict = {}
    optimizers = {"actor": model.actor.optimizer, "critic": model.critic.optimizer}
    named = {"actor": lambda: dict(model.actor.named_parameters()),
             "critic": lambda: {f"critic.{k}": p for k, p in model.critic.named_parameters()}}
    if model.ent_coef_optimizer is not None:
        optimizers["ent_coef"] = model.ent_coef_optimizer
        named["ent_coef"] = lambda: {"log_ent_coef": model.log_ent_coef}
    record_steps(monkeypatch, optimizers, named, sb3_grads)
    model.train(gradient_steps=steps, batch_size=hp.batch_size)

    ours_grads: dict = {}
    for bank, optimizer in (("actor", agent.actor_optimizer),
                            ("critic", agent.critic_optimizer)):
        original = optimizer.step

        def recording(grad, lr, active=None, _bank=bank, _original=original):
            ours_grads.setdefault(_bank, []).append(agent.sb3_named(_bank, grad.clone(), 0))
            return _original(grad, lr, active)

        optimizer.step = recording
    if agent.learn_ent_coef:
        original_ent = agent.ent_optimizer.step

        def recording_ent(grad, lr, active=None):
            log_ent_coef = agent.ent_params.split(grad)["log_ent_coef"][0]
            ours_grads.setdefault("ent_coef", []).append({"log_ent_coef": log_ent_coef.clone()})
            return original_ent(grad, lr, active)

        agent.ent_optimizer.step = recording_ent
    stats = agent.update(steps)

    assert set(ours_grads) == set(sb3_grads)
    for bank in sb3_grads:
        assert len(ours_grads[bank]) == len(sb3_grads[bank]) == steps
        for k in range(steps):
            for name, value in sb3_grads[bank][k].items():
                key = f"actor.{name}" if bank == "actor" else name
                assert_close(ours_grads[bank][k][key], value, f"{bank} gradient {name}, step {k}")
    logged = model.logger.name_to_value
    for name in ("critic_loss", "actor_loss", "ent_coef") + (
            ("ent_coef_loss",) if agent.learn_ent_coef else ()):
        assert_close(stats[name][0], logged[f"train/{name}"], name)
    for name, value in model.policy.state_dict().items():  # actor, critics and targets
        assert_close(agent.sb3_policy_state(0)[name], value, f"{name} after the steps")
    if agent.learn_ent_coef:
        assert_close(agent.ent_params["log_ent_coef"][0].detach(), model.log_ent_coef.detach(),
                     "log_ent_coef after the steps")


def test_act_equals_sb3_actor():
    hp = SACHyperparameters(net_arch=[16], learning_starts=0, batch_size=4)
    model = sb3_sac(hp, 3)
    agent = BatchedSAC(3, model.action_space, hp, BatchRNG(keys(1)), [3], n_envs=2)
    obs = np.array([[[0.3, -0.9, 1.5], [-1.0, 0.1, -4.0]]], dtype=np.float32)
    twin = BatchRNG(keys(1))
    noise = twin.normal((agent.BLOCK_ROWS, 2, 1)).astype(np.float32)[0, 0]
    actions = agent.act(obs)
    with torch.no_grad():
        mean, log_std, _ = model.actor.get_action_dist_params(torch.from_numpy(obs[0]))
        sb3_actions = torch.tanh(mean + torch.from_numpy(noise) * log_std.exp())
    assert_close(actions[0], sb3_actions, "sampled actions")
    assert_close(agent.act(obs, deterministic=True)[0], torch.tanh(mean), "deterministic")
    sb3_env_actions, _ = model.predict(obs[0], deterministic=True)
    assert_close(agent.policy(0)(obs[0]), sb3_env_actions, "policy(0) vs SB3's predict")


# --- independence and batch-size invariance -----------------------------------------------

class ToyTask:
    """S independent noisy linear systems with 2 actions (or 1, pushing the first and last
    coordinates): reward -|x|^2, terminated when |x|_inf > 2, truncated every 9 steps."""

    def __init__(self, env_keys: np.ndarray, n_envs: int) -> None:
        self.rng = BatchRNG(env_keys)
        self.n_envs = n_envs
        self.x = 0.5 * self.rng.normal((n_envs, 3))
        self.t = np.zeros((len(env_keys), n_envs), dtype=np.int64)

    def step(self, actions: np.ndarray):
        if actions.shape[-1] == 1:
            push = np.concatenate([actions, np.zeros_like(actions), actions], -1)
        else:
            push = np.concatenate([actions, actions[..., :1]], -1)
        x = 0.9 * self.x + 0.3 * push + 0.2 * self.rng.normal((self.n_envs, 3))
        self.t += 1
        rewards = -(x ** 2).sum(-1)
        terminated = np.abs(x).max(-1) > 2.0
        truncated = (self.t % 9 == 0) & ~terminated
        fresh = 0.5 * self.rng.normal((self.n_envs, 3))
        terminal = x.astype(np.float32)
        self.x = np.where((terminated | truncated)[..., None], fresh, x)
        return self.x.astype(np.float32), rewards, terminated, truncated, terminal


SPACE = gym.spaces.Box(np.array([-1.0, 0.0], np.float32), np.array([1.0, 2.0], np.float32))


def run_sac(seeds: list[int], hp: SACHyperparameters, ticks: int, n_envs: int = 2,
            space: gym.spaces.Box = SPACE, learning=None):
    """``learning``: (tick, seed) -> whether the seed learns at that tick's update."""
    all_keys, env_keys = keys(8), keys(8, offset=50)
    agent = BatchedSAC(3, space, hp, BatchRNG(all_keys[seeds]), [500 + s for s in seeds],
                       n_envs=n_envs)
    task = ToyTask(env_keys[seeds], n_envs)
    obs = task.x.astype(np.float32)
    history, stats = [], []
    for t in range(ticks):
        actions = agent.act(obs)
        history.append(actions)
        next_obs, rewards, terminated, truncated, terminal = task.step(agent.env_actions(actions))
        done = terminated | truncated
        agent.store(obs, actions, rewards, np.where(done[..., None], terminal, next_obs),
                    terminated)
        if agent.update_due:
            mask = None if learning is None else np.array([learning(t, s) for s in seeds])
            stats.append(agent.update(learning=mask))
        obs = next_obs
    return agent, np.stack(history, axis=1), stats


@pytest.mark.parametrize("space, n_envs", [
    (SPACE, 2),
    (gym.spaces.Box(0.0, 1.0, (1,), np.float32), 1),  # one action, one env: the car's
])
def test_batch_size_invariance(space, n_envs):
    """Seeds 0..4 in one batch and each alone: bit-identical actions, parameters, targets,
    log alpha, Adam states, replay buffers and losses (past the warm-up, the buffer full)."""
    hp = SACHyperparameters(net_arch=[16, 16], batch_size=12, buffer_size=40,
                            learning_starts=10, train_freq=2, gradient_steps=2,
                            learning_rate=3e-3, tau=0.1)
    ticks = 60
    batch, batch_actions, batch_stats = run_sac([0, 1, 2, 3, 4], hp, ticks, n_envs, space)
    assert batch.replay.full and len(batch_stats) > 20
    state = batch.state_dict()
    for s in range(5):
        alone, alone_actions, alone_stats = run_sac([s], hp, ticks, n_envs, space)
        assert_seed_as_alone(s, (state, batch_actions, batch_stats),
                             (alone.state_dict(), alone_actions, alone_stats))


def test_seeds_outside_learning_cost_nothing_and_the_others_keep_their_bits():
    """Updates of some seeds only (a workspace of the learning seeds, rebuilt as their number
    changes): each seed gets the bits it gets alone with the same schedule; a seed outside
    ``learning`` keeps its parameters and reports NaN losses."""
    hp = SACHyperparameters(net_arch=[16, 16], batch_size=12, buffer_size=40,
                            learning_starts=10, train_freq=2, gradient_steps=2,
                            learning_rate=3e-3, tau=0.1)

    def learning(tick: int, seed: int) -> bool:  # 5, 4, 3 and 2 seeds learning at times
        return {1: tick < 30, 2: not 20 <= tick < 40, 4: tick < 12 or tick >= 45}.get(seed, True)

    ticks, seeds = 60, [0, 1, 2, 3, 4]
    batch, batch_actions, batch_stats = run_sac(seeds, hp, ticks, learning=learning)
    state = batch.state_dict()
    held = [np.array([not learning(t, s) for s in seeds]) for t in range(ticks)
            if (t + 1) % hp.train_freq == 0 and (t + 1) * 2 > hp.learning_starts]
    assert len(held) == len(batch_stats) and {int(h.sum()) for h in held} >= {0, 1, 2, 3}
    for stats, mask in zip(batch_stats, held):
        assert np.all(np.isnan(stats["critic_loss"][mask]))
        assert not np.any(np.isnan(stats["critic_loss"][~mask]))
    for s in seeds:
        alone, alone_actions, alone_stats = run_sac([s], hp, ticks,
                                                    learning=lambda t, _s, s=s: learning(t, s))
        assert_seed_as_alone(s, (state, batch_actions, batch_stats),
                             (alone.state_dict(), alone_actions, alone_stats))


# --- building blocks ------------------------------------------------------------------------

def test_actions_rescaled_to_box_and_deterministic_policy():
    hp = SACHyperparameters(net_arch=[8], learning_starts=0, batch_size=4)
    agent = BatchedSAC(3, SPACE, hp, BatchRNG(keys(2)), [0, 1], n_envs=3)
    assert np.allclose(agent.env_actions(np.array([[-1.0, -1.0], [1.0, 1.0], [0.0, 0.0]])),
                       [[-1.0, 0.0], [1.0, 2.0], [0.0, 1.0]])
    obs = np.random.default_rng(0).normal(size=(2, 3, 3)).astype(np.float32)
    sampled = agent.act(obs)
    assert np.all(np.abs(sampled) <= 1.0)
    deterministic = agent.act(obs, deterministic=True)
    mean, _ = agent._actor(torch.from_numpy(obs))
    assert np.array_equal(deterministic, torch.tanh(mean).detach().numpy())
    policies = [agent.policy(s) for s in range(2)]
    for s in range(2):
        expected = agent.env_actions(deterministic[s])
        assert np.array_equal(policies[s](obs[s]), expected)
        assert np.array_equal(policies[s](obs[s, 1]), expected[1])
        assert np.all((expected >= SPACE.low) & (expected <= SPACE.high))
    with torch.no_grad():
        agent.actor_params.flat.add_(1.0)
    assert np.array_equal(policies[0](obs[0]), agent.env_actions(deterministic[0]))


def test_warmup_actions_are_uniform_stream_draws():
    hp = SACHyperparameters(net_arch=[8], learning_starts=4, batch_size=4)
    agent = BatchedSAC(3, SPACE, hp, BatchRNG(keys(2)), [0, 1])
    twin = BatchRNG(keys(2))
    expected = 2.0 * twin.random((agent.BLOCK_ROWS, 1, 2)).astype(np.float32) - 1.0
    obs = np.zeros((2, 1, 3), np.float32)
    for t in range(4):
        actions = agent.act(obs)
        assert np.array_equal(actions, expected[:, t])
        agent.store(obs, actions, np.zeros((2, 1)), obs, np.zeros((2, 1), bool))
    policy_actions = agent.act(obs)  # past learning_starts: the policy's sample
    assert not np.array_equal(policy_actions, expected[:, 4])


def test_truncation_bootstraps_termination_does_not():
    """With Q = 0 and target Q' = 3 everywhere and alpha = 0: a terminated transition's
    target is its reward 1, a truncated one's (stored as not done) 1 + gamma * 3."""
    hp = SACHyperparameters(net_arch=[8], learning_starts=0, batch_size=2, gamma=0.5,
                            ent_coef=0.0)
    agent = BatchedSAC(3, SPACE, hp, BatchRNG(keys(1)), [0])
    with torch.no_grad():
        agent.critic_params["q.1.weight"].zero_()  # both critics' output layers
        agent.critic_params["q.1.bias"].zero_()
        agent.target_params["q.1.weight"].zero_()
        agent.target_params["q.1.bias"].fill_(3.0)
    obs = np.zeros((1, 1, 3), np.float32)
    action = np.zeros((1, 1, 2), np.float32)
    agent.store(obs, action, [[1.0]], obs, np.array([[True]]))  # terminated
    agent.store(obs, action, [[1.0]], obs, np.array([[False]]))  # truncated: not done
    batch = [torch.from_numpy(getattr(agent.replay, name)[:, :2, 0])
             for name in ("observations", "actions", "next_observations", "dones", "rewards")]
    noise = torch.zeros(1, 2, 2)
    stats = agent.gradient_step(*batch, noise, noise)
    # 0.5 * (MSE of qf0 + MSE of qf1), both (0 - [1, 2.5])^2 averaged
    assert stats["critic_loss"][0] == pytest.approx(0.5 * 2 * (1.0 + 2.5 ** 2) / 2, rel=1e-6)


def test_state_dict_round_trip_continues_identically():
    hp = SACHyperparameters(net_arch=[8, 8], batch_size=6, buffer_size=30, learning_starts=5,
                            learning_rate=1e-3)
    agent, _, _ = run_sac([0, 1], hp, ticks=12)
    state = agent.state_dict()
    assert all(isinstance(v, np.ndarray) and v.shape[0] == 2 for v in state.values())
    clone = BatchedSAC(3, SPACE, hp, BatchRNG(agent.rng.keys), [9, 9], n_envs=2)
    clone.load_state_dict(state)
    clone.rng.counter = agent.rng.counter
    obs = np.random.default_rng(2).normal(size=(2, 2, 3)).astype(np.float32)
    for _ in range(5):
        a1, a2 = agent.act(obs), clone.act(obs)
        assert np.array_equal(a1, a2)
        for x in (agent, clone):
            x.store(obs, a1, np.ones((2, 2)), obs, np.zeros((2, 2), bool))
            x.update()
    for name, value in agent.state_dict().items():
        assert np.array_equal(clone.state_dict()[name], value), name


def test_update_schedule_follows_sb3_learn_loop():
    """SB3 trains after every train_freq env steps once more than learning_starts steps
    were taken: with learning_starts 5 and train_freq 3, after steps 6, 9, 12, ..."""
    hp = SACHyperparameters(net_arch=[8], batch_size=4, learning_starts=5, train_freq=3,
                            gradient_steps=-1)
    agent = BatchedSAC(3, SPACE, hp, BatchRNG(keys(1)), [0])
    obs = np.zeros((1, 1, 3), np.float32)
    due = []
    for step in range(1, 16):
        agent.store(obs, agent.act(obs), np.zeros((1, 1)), obs, np.zeros((1, 1), bool))
        if agent.update_due:
            due.append(step)
            agent.update()
    assert due == [6, 9, 12, 15]
    assert agent.n_updates == 4 * 3  # gradient_steps -1: as many as steps collected


def test_to_sb3_round_trip():
    """A trained seed written into an SB3 model predicts as policy(s); load_sb3 reads it
    back bit for bit (actor, critics, targets, log alpha)."""
    hp = SACHyperparameters(net_arch=[8, 8], batch_size=6, buffer_size=30, learning_starts=5,
                            learning_rate=1e-2)
    agent, _, _ = run_sac([0, 1], hp, ticks=15)

    class SpacesEnv(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        action_space = SPACE

        def reset(self, *, seed=None, options=None):
            return np.zeros(3, np.float32), {}

        def step(self, action):
            return np.zeros(3, np.float32), 0.0, False, False, {}

    model = SAC("MlpPolicy", SpacesEnv(), device="cpu", policy_kwargs={"net_arch": [8, 8]})
    agent.to_sb3(1, model)
    obs = np.random.default_rng(3).normal(size=(5, 3)).astype(np.float32)
    sb3_actions, _ = model.predict(obs, deterministic=True)
    assert_close(agent.policy(1)(obs), sb3_actions, "SB3's predict after to_sb3")
    fresh = BatchedSAC(3, SPACE, hp, BatchRNG(keys(1)), [99])
    fresh.load_sb3([model])
    for bank in ("actor", "critic", "critic_target"):
        ours = agent.sb3_named(bank, agent._bank(bank).flat, 1)
        back = fresh.sb3_named(bank, fresh._bank(bank).flat, 0)
        for name, value in ours.items():
            assert torch.equal(back[name], value), name
    assert torch.equal(fresh.ent_params.flat[0], agent.ent_params.flat[1])
