"""Running return normalisation (hebbrun.rl.normalize) on hand-computed values and against
stable-baselines3's VecNormalize(norm_obs=False, norm_reward=True) on the same reward streams."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from hebbrun.rl.normalize import RunningReturnNormalizer


def test_two_steps_hand_computed():
    """r = 1 then 2, gamma 0.5, one env: the running variance of G = 1, 2.5 from SB3's
    initial mean 0, variance 1, count 1e-4; the reward divided by sqrt(var + 1e-8)."""
    norm = RunningReturnNormalizer(1, 1, gamma=0.5, clip_reward=1e6)
    first = norm.step(np.array([[1.0]]))
    # G = 1: delta 1, count 1.0001, mean 1 / 1.0001, var (1e-4 + 1e-4 / 1.0001) / 1.0001
    mean1 = 1 / 1.0001
    var1 = (1e-4 + 1e-4 / 1.0001) / 1.0001
    assert norm.mean[0] == pytest.approx(mean1, rel=1e-14)
    assert norm.var[0] == pytest.approx(var1, rel=1e-14)
    assert first[0, 0] == pytest.approx(1 / math.sqrt(var1 + 1e-8), rel=1e-12)  # 70.71...
    assert first[0, 0] == pytest.approx(70.7142, rel=1e-5)
    second = norm.step(np.array([[2.0]]))
    # G = 0.5 * 1 + 2 = 2.5: delta 2.5 - mean1, count 2.0001
    delta = 2.5 - mean1
    var2 = (var1 * 1.0001 + delta ** 2 * 1.0001 / 2.0001) / 2.0001
    assert norm.returns[0, 0] == 2.5
    assert norm.count[0] == pytest.approx(2.0001)
    assert norm.var[0] == pytest.approx(var2, rel=1e-14)
    assert second[0, 0] == pytest.approx(2 / math.sqrt(var2 + 1e-8), rel=1e-12)
    # an episode end zeroes the return, not the statistics
    norm.reset(np.array([True]))
    assert norm.returns[0, 0] == 0.0 and norm.var[0] == pytest.approx(var2, rel=1e-14)


def test_clipped_at_clip_reward_and_never_centred():
    norm = RunningReturnNormalizer(2, 1, gamma=0.99, clip_reward=10.0)
    out = norm.step(np.array([[1.0], [-1.0]]))
    assert out.tolist() == [[10.0], [-10.0]]  # 1 / sqrt(2e-4) = 70.7, clipped
    # a zero reward stays zero whatever the mean of the returns
    assert norm.step(np.array([[0.0], [0.0]])).tolist() == [[0.0], [0.0]]


def test_masked_seeds_keep_their_return_and_statistics():
    norm = RunningReturnNormalizer(2, 1, gamma=0.9)
    norm.step(np.array([[3.0], [3.0]]))
    before = norm.state_dict()
    out = norm.step(np.array([[5.0], [5.0]]), mask=np.array([True, False]))
    after = norm.state_dict()
    for name, value in after.items():
        assert value[1].tolist() == before[name][1].tolist(), name
    assert after["reward_norm.returns"][0, 0] == pytest.approx(0.9 * 3 + 5)
    # the held seed's reward is still scaled with its own (unchanged) variance
    assert out[1, 0] == pytest.approx(min(5 / math.sqrt(before["reward_norm.var"][1] + 1e-8),
                                          10.0))


class _RewardStream(gym.Env):
    """Emits a fixed reward stream; the episode ends (terminated) at the listed steps."""

    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, rewards, ends):
        self.rewards, self.ends, self.t = list(rewards), set(ends), 0

    def reset(self, *, seed=None, options=None):
        return np.zeros(1, np.float32), {}

    def step(self, action):
        reward = self.rewards[self.t]
        done = self.t in self.ends
        self.t += 1
        return np.zeros(1, np.float32), reward, done, False, {}


def _streams(n_envs: int, steps: int, seed: int):
    rng = np.random.default_rng(seed)
    # rewards of very different scales (eq. 5-1 about 1, crash penalties -100)
    rewards = rng.normal(0.5, 1.0, (n_envs, steps)) - 100.0 * (rng.random((n_envs, steps)) < 0.05)
    ends = [sorted(rng.choice(steps, size=4, replace=False)) for _ in range(n_envs)]
    return rewards, ends


def _vec_normalize(rewards, ends, gamma):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    envs = DummyVecEnv([lambda r=r, e=e: _RewardStream(r, e) for r, e in zip(rewards, ends)])
    return VecNormalize(envs, norm_obs=False, norm_reward=True, gamma=gamma, clip_reward=10.0)


@pytest.mark.parametrize("n_envs", [1, 3])
def test_equals_sb3_vec_normalize_per_seed(n_envs):
    """Three seeds, each its own VecNormalize over its n_envs copies: the same rewards (to
    float64 rounding), returns zeroed at the same episode ends."""
    steps, gamma = 60, 0.95
    streams = [_streams(n_envs, steps, seed) for seed in range(3)]
    references = [_vec_normalize(r, e, gamma) for r, e in streams]
    for ref in references:
        ref.reset()
    norm = RunningReturnNormalizer(3, n_envs, gamma=gamma, clip_reward=10.0)
    actions = np.zeros((n_envs, 1), np.float32)
    lowest = 0.0
    for t in range(steps):
        expected, dones = [], []
        for ref in references:
            _, reward, done, _ = ref.step(actions)
            expected.append(reward)
            dones.append(done)
        rewards = np.array([r[:, t] for r, _ in streams], dtype=np.float32)
        ours = norm.step(rewards)
        norm.reset(np.array(dones))
        np.testing.assert_allclose(ours, np.array(expected), rtol=1e-6, atol=0)
        lowest = min(lowest, float(np.min(expected)))
        for s, ref in enumerate(references):
            assert norm.var[s] == pytest.approx(ref.ret_rms.var, rel=1e-9)
            np.testing.assert_allclose(norm.returns[s], ref.returns, rtol=1e-9, atol=1e-12)
    assert lowest < -1.0  # crash-sized rewards reached the learner scaled or clipped


def test_bad_shapes_refused():
    norm = RunningReturnNormalizer(2, 1)
    with pytest.raises(ValueError, match=r"rewards: shape \(3, 1\), expected \(2, 1\)"):
        norm.step(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="clip_reward must be positive"):
        RunningReturnNormalizer(1, 1, clip_reward=0.0)
