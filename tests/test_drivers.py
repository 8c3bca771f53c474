"""The episode driver, the batched evaluation and the checkpointer (hebbrun.protocols.drivers):
same seeds give the same episodes as a plain gymnasium loop, whichever vector env carries
them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from omegaconf import OmegaConf

import hebbrun  # noqa: F401  (registers the envs)
from hebbrun.core.declarations import env_declaration
from hebbrun.envs.double_pendulum import DoublePendulumCartEnv
from hebbrun.protocols.drivers import Checkpointer, EpisodeDriver, evaluate_episodes, vector_env


class Alternate:
    """A fixed batched 'learner': action 1 while the pole leans right, records the calls."""

    def __init__(self, batch_size: int) -> None:
        self.batch_size = batch_size
        self.ended: list[list[int]] = []
        self.observed = 0

    def act(self, observation, learning):
        return (observation[:, 2] > 0).astype(np.int64)

    def observe(self, feedback, learning):
        assert feedback.done is not None and feedback.reward is not None
        self.observed += 1

    def end_episode(self, mask=None):
        self.ended.append(np.flatnonzero(mask).tolist())

    def diagnostics(self):
        return {"mean_modulation": np.arange(self.batch_size, dtype=float)}

    def reset_diagnostics(self, mask=None):
        pass


def plain_gymnasium_episodes(gym_id: str, seeds: list[int], episodes: int) -> list[list]:
    """(return, length) of each copy's first episodes, one gym.make env per copy."""
    out = []
    for seed in seeds:
        env = gym.make(gym_id)
        obs, _ = env.reset(seed=seed)
        rows = []
        while len(rows) < episodes:
            ret, length, done = 0.0, 0, False
            while not done:
                obs, reward, terminated, truncated, _ = env.step(int(obs[2] > 0))
                ret, length, done = ret + reward, length + 1, terminated or truncated
            rows.append((ret, length))
            obs, _ = env.reset()
        out.append(rows)
    return out


def test_the_driver_gives_the_episodes_of_a_plain_gymnasium_loop():
    env = env_declaration(OmegaConf.create({"name": "cartpole"}))
    seeds = [3, 11, 29]
    learner = Alternate(3)
    driver = EpisodeDriver(vector_env(env, 3), learner, seed=seeds)
    seen: list[list] = [[] for _ in seeds]
    running = np.ones(3, dtype=bool)
    while running.any():
        done = driver.step(running)
        if done.any():
            read = driver.end_episodes(done, ("mean_modulation", "missing"))
            assert read == {int(b): {"mean_modulation": float(b), "missing": None}
                            for b in np.flatnonzero(done)}
            for b in np.flatnonzero(done):
                seen[b].append((float(driver.returns[b]), int(driver.lengths[b])))
                running[b] = len(seen[b]) < 4
        driver.restart()
    assert seen == plain_gymnasium_episodes("CartPole-v0", seeds, 4)


def test_batched_evaluation_matches_one_cart_at_a_time():
    """evaluate_episodes on the pendulum's vector env = the one-cart env from the same
    start states (finished carts restart and stop counting)."""
    env = env_declaration(OmegaConf.create({"name": "double_pendulum", "theta0": 0.05,
                                            "phi0": 0.0, "horizon": 60}))
    venv = vector_env(env, 6)
    result = evaluate_episodes(lambda obs: (obs[:, 2] > 0).astype(int), venv,
                               seed=np.random.SeedSequence(5))
    starts = vector_env(env, 6)
    starts.reset(seed=np.random.SeedSequence(5))
    for b in range(6):
        single = DoublePendulumCartEnv(theta0=0.05, phi0=0.0, horizon=60)
        single.reset(seed=0)
        single.state = tuple(starts.state[b])
        length, truncated = 0, False
        while True:
            obs, _, terminated, truncated, _ = single.step(int(single.state[2] > 0))
            length += 1
            if terminated or truncated:
                break
        assert result["length"][b] == length and result["balanced"][b] == truncated
        assert result["return"][b] == length  # reward 1 per step


def test_checkpointer_rows_and_stop_rule():
    evaluations = iter([np.array([True, False]), np.array([True, True])])
    book = Checkpointer({"start_theta": 0.1, "start_phi": 0.0}, lambda: next(evaluations),
                        checkpoints=[2, 50], window=2, horizon=10, max_episodes=4,
                        stop_accuracy=100.0, started=0.0)
    assert not book.add(-3.0, 3)
    assert book.add(10.0, 10)  # episode 2 is a checkpoint
    assert book.checkpoint(steps=13, cumulative_reward=13.0) == 50.0
    row = book.rows[-1]
    assert row["episodes"] == 2 and row["train_accuracy"] == 50.0
    assert row["mean_episode_length"] == 6.5 and row["start_theta"] == 0.1
    assert not book.should_stop()
    book.add(10.0, 10)
    assert book.should_stop()  # the last 2 episodes balanced: 100 %

    class Learner:
        artifact_suffix = ".npz"

        def dump(self, index):
            return b""

    result = book.finish(23, 23.0, "arm", 0, Learner(), 0)
    assert [row["episodes"] for row in book.rows] == [2, 3]
    assert result.run["final_eval_accuracy"] == 100.0 and result.run["episodes"] == 3
    assert [t["stage"] for t in result.timing] == ["ep2", "ep3", "total"]


def test_an_env_without_a_vector_env_is_refused():
    car = env_declaration(OmegaConf.create({"name": "car_track"}))
    with pytest.raises(ValueError, match="declares no vector env"):
        vector_env(car, 2)
