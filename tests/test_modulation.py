"""Modulation schemes on hand-computed values (eqs. 2-13, 2-14, 3-1..3-6, 5-1, 5-5..5-9)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from omegaconf import OmegaConf

from hebbrun.core.config import ConfigError, validate_node
from hebbrun.core.declarations import env_declaration
from hebbrun.modulation import (
    DelayedCredit,
    GlobalRewardConfig,
    ModulationContext,
    WallAvoidance,
    WallAvoidanceConfig,
    distance_speed_reward,
    episode_global_reward,
    episodic_modulation,
    eq_5_1_weights,
    front_distance_reward,
    global_reward,
    global_reward_modulation,
    state_norm_reward,
    wall_modulation,
    wall_turn_delta,
)

# wall 0 points along +x, wall 1 along +y: at heading h (degrees, in [0, 180]) the feeler
# makes beta = h with wall 0 and beta = |90 - h| with wall 1.
WALLS = np.array([[0.0, 0.0, 100.0, 0.0], [0.0, 0.0, 0.0, 100.0]])


def wall_avoidance(cfg, batch: int, walls=WALLS) -> WallAvoidance:
    """The scheme as a car learner gets it: built with the track's walls."""
    env = env_declaration(OmegaConf.create({"name": "car_track"})).with_data(walls=walls)
    return WallAvoidance(cfg, ModulationContext(batch, env))


def _scheme(variant: str) -> WallAvoidance:
    return wall_avoidance(WallAvoidanceConfig(variant=variant), 1)


def _set(s: WallAvoidance, wall: int, angle: float, m: float = 0.0) -> None:
    s.last_wall[0], s.last_angle[0], s.modulation[0] = wall, angle, m


def _tick(s: WallAvoidance, heading: float, wall: int) -> float:
    return float(s.update(np.array([heading]), np.array([wall]))[0])


def test_equation_helpers():
    # eq. 2-13 judged at beta_k (the equation): beta_k 100 > 90 -> 103 - 100; 80 -> 80 - 77
    assert wall_turn_delta(100.0, 103.0, 100.0) == pytest.approx(3.0)
    assert wall_turn_delta(80.0, 77.0, 80.0) == pytest.approx(3.0)
    # judged at beta_{k+1} (the appendix code): 95 -> 85 crosses 90, so the sign flips
    assert wall_turn_delta(95.0, 85.0, 85.0) == pytest.approx(10.0)
    assert wall_turn_delta(95.0, 85.0, 95.0) == pytest.approx(-10.0)
    np.testing.assert_allclose(wall_modulation(np.array([3.0, -2.0]), 2.0), [1.5, -1.0])


@pytest.mark.parametrize("variant", ["code", "equation"])
def test_no_wall(variant):
    s = _scheme(variant)
    assert _tick(s, 10.0, -1) == 0.0
    assert s.last_wall[0] == -1


@pytest.mark.parametrize("variant,expected_m", [("code", 0.3), ("equation", 0.0)])
def test_first_sighting_only_records(variant, expected_m):
    s = _scheme(variant)
    _set(s, -1, 0.0, m=0.3)  # the code keeps the previous m on this early return
    assert _tick(s, 100.0, 0) == pytest.approx(expected_m)
    assert s.last_wall[0] == 0 and s.last_angle[0] == pytest.approx(100.0)


@pytest.mark.parametrize("variant", ["code", "equation"])
def test_same_wall_turning_away_is_positive(variant):
    s = _scheme(variant)
    _set(s, 0, 100.0)
    assert _tick(s, 103.0, 0) == pytest.approx(1.5)  # beta 100 -> 103, beta > 90
    _set(s, 0, 80.0)
    assert _tick(s, 77.0, 0) == pytest.approx(1.5)  # beta 80 -> 77, beta <= 90
    _set(s, 0, 80.0)
    assert _tick(s, 82.0, 0) == pytest.approx(-1.0)  # turning towards the wall
    assert s.last_angle[0] == pytest.approx(82.0)


def test_sign_picked_by_angle_at_k_plus_1_in_code_and_at_k_in_equation():
    code, eq = _scheme("code"), _scheme("equation")
    _set(code, 0, 89.0)
    _set(eq, 0, 89.0)
    assert _tick(code, 91.0, 0) == pytest.approx(1.0)  # beta_{k+1} = 91 > 90: (91-89)/2
    assert _tick(eq, 91.0, 0) == pytest.approx(-1.0)  # beta_k = 89 <= 90: (89-91)/2


@pytest.mark.parametrize("variant", ["code", "equation"])
def test_wall_changed_compares_with_the_wall_seen_at_k(variant):
    s = _scheme(variant)
    _set(s, 0, 100.0)
    assert _tick(s, 103.0, 1) == pytest.approx(1.5)  # beta to wall 0 (seen at k) = 103
    assert s.last_wall[0] == 1 and s.last_angle[0] == pytest.approx(13.0)  # angle to wall 1


@pytest.mark.parametrize("variant", ["code", "equation"])
def test_wall_left_compares_with_the_wall_seen_at_k(variant):
    s = _scheme(variant)
    _set(s, 0, 100.0)
    assert _tick(s, 97.0, -1) == pytest.approx(-1.5)
    assert s.last_wall[0] == -1
    # the next tick without a wall: m = 0 in both
    assert _tick(s, 97.0, -1) == 0.0


def test_code_keeps_old_m_on_first_sighting_right_after_leaving():
    code, eq = _scheme("code"), _scheme("equation")
    for s in (code, eq):
        _set(s, 0, 100.0)
        _tick(s, 97.0, -1)  # wall left: m = -1.5
    assert _tick(code, 97.0, 1) == pytest.approx(-1.5)  # early return keeps m
    assert _tick(eq, 97.0, 1) == 0.0


def test_code_no_wall_after_reset_keeps_zero_state():
    s = _scheme("code")
    _set(s, -1, 0.0, m=0.7)
    assert _tick(s, 0.0, -1) == pytest.approx(0.7)  # last angle already 0: m kept (code)
    s.reset()
    assert _tick(s, 0.0, -1) == 0.0  # after reset the angle is "None": m set to 0


def test_batched_cases_at_once():
    s = wall_avoidance(WallAvoidanceConfig(), 3)
    s.last_wall[:] = [0, 0, -1]
    s.last_angle[:] = [100.0, 100.0, np.nan]
    m = s.update(np.array([103.0, 97.0, 10.0]), np.array([0, -1, -1]))
    np.testing.assert_allclose(m, [1.5, -1.5, 0.0])


def test_bad_variant():
    with pytest.raises(ConfigError, match="variant"):  # the schema refuses it
        validate_node("modulation", OmegaConf.create({"name": "wall_avoidance",
                                                      "variant": "nope"}))


# --------------------------------------------------------------------------- global reward


def test_particular_rewards():
    y = np.zeros((2, 11))
    y[1, 5] = 0.5
    speed = np.array([[15.0, 12.0], [3.0, 4.0]])
    w_d, w_s = eq_5_1_weights()  # the global_reward schema's defaults: 1.3, 0.3
    assert (w_d, w_s) == (1.3, 0.3)
    np.testing.assert_allclose(distance_speed_reward(y, speed, w_d, w_s),
                               [1.3 + 0.3 * math.hypot(15, 12), 1.3 * 0.5 + 0.3 * 5.0])
    assert distance_speed_reward(y, speed, w_d, w_s)[0] == pytest.approx(7.0628, abs=1e-4)
    np.testing.assert_allclose(front_distance_reward(y), [1.0, 0.5])  # eq. 3-5
    state = np.array([[1.0, 0.0, 0.1, 0.0], [0.0, 2.0, 0.0, 0.0]])
    np.testing.assert_allclose(state_norm_reward(state, GlobalRewardConfig().state_weights),
                               [-math.sqrt(0.1**2 + 0.13**2), -0.2])  # eqs. 5-5, 5-6


def test_global_reward_and_modulation():
    np.testing.assert_allclose(global_reward(np.array([1.0, 2.0, 6.0])), 3.0)  # eq. 3-1
    # eq. 3-3: R_{k+1} - R_k = (r_{k+N} - r_k) / N
    r = np.array([1.0, 2.0, 6.0, 4.0])
    assert global_reward(r[1:]) - global_reward(r[:3]) == pytest.approx((r[3] - r[0]) / 3)
    assert global_reward_modulation(np.array(4.0), np.array(1.0), 3, 2.0) == pytest.approx(
        math.tanh(2.0 * 3.0 / 3))  # eq. 3-6


def test_delayed_credit_sample_k_learned_at_k_plus_n():
    credit = DelayedCredit(GlobalRewardConfig(horizon=2, gain=2.0), 1, 1, 1)
    rewards = [1.0, 2.0, 4.0, 3.0, 3.0]
    due_samples, due_m = [], []
    for j, r in enumerate(rewards):
        m, pre, post, due = credit.step(np.array([[float(j)]]), np.array([[10.0 + j]]),
                                        np.array([r]))
        if due[0]:
            due_samples.append((pre[0, 0], post[0, 0]))
            due_m.append(m[0])
        else:
            assert m[0] == 0.0
    assert due_samples == [(0.0, 10.0), (1.0, 11.0), (2.0, 12.0)]  # sample j - N at tick j
    np.testing.assert_allclose(due_m, [math.tanh(2 * (4 - 1) / 2), math.tanh(2 * (3 - 2) / 2),
                                       math.tanh(2 * (3 - 4) / 2)])


def test_delayed_credit_reset_discards_pending():
    credit = DelayedCredit(GlobalRewardConfig(horizon=2), 2, 1, 1)
    for j in range(3):
        credit.step(np.zeros((2, 1)), np.zeros((2, 1)), np.array([j, j], dtype=float))
    credit.reset(np.array([True, False]))
    _, _, _, due = credit.step(np.zeros((2, 1)), np.zeros((2, 1)), np.zeros(2))
    np.testing.assert_array_equal(due, [False, True])
    _, _, _, due = credit.step(np.zeros((2, 1)), np.zeros((2, 1)), np.zeros(2))
    np.testing.assert_array_equal(due, [False, True])
    _, _, _, due = credit.step(np.zeros((2, 1)), np.zeros((2, 1)), np.zeros(2))
    np.testing.assert_array_equal(due, [True, True])  # N ticks after the reset


def test_immediate_credit_is_the_appendix_wall_avoidance2_trailing_change():
    """ImmediateCredit against a literal transcription of the appendix's wall_avoidance2
    (deque of N rewards, self.Reward = history[0] of the previous tick, m = change with the
    local reward divided by N): equal from the first full 5-tick difference on, with
    tanh(gain x) in place of the code's plain x."""
    from collections import deque

    from hebbrun.modulation.global_reward import ImmediateCredit, make_credit

    N = 5
    rewards = [6.5, 6.6, 6.2, 5.9, 6.0, 6.4, 7.0, 7.06, 6.1, 5.0, 5.4]  # after each move
    history, Reward, code_m = deque(maxlen=N), 0.0, []
    for r in rewards:
        history.append(r / N)
        m = 0.0
        if len(history) == history.maxlen:
            m = history[-1] - Reward
        code_m.append(m)
        Reward = history[0]
    credit = make_credit(GlobalRewardConfig(horizon=N, gain=1.0, credit="immediate"), 1, 1, 1)
    assert isinstance(credit, ImmediateCredit)
    ours = [credit.step(np.array([r]))[0][0] for r in rewards]
    assert ours[:N] == [0.0] * N  # the code's tick N-1 uses a 4-tick difference; we wait
    for k in range(N, len(rewards)):
        assert ours[k] == pytest.approx(global_reward_modulation(rewards[k], rewards[k - N], N,
                                                                 1.0))
        assert math.atanh(ours[k]) == pytest.approx(code_m[k])
    credit.reset()
    assert credit.step(np.array([1.0]))[1].tolist() == [False]
    with pytest.raises(ConfigError, match="credit"):  # the schema refuses it
        validate_node("modulation", OmegaConf.create({"name": "global_reward",
                                                      "credit": "later"}))


# --------------------------------------------------------------------------- episodic


def test_episodic_modulation():
    R = episode_global_reward(np.array([200, 50, 0]), 200)  # eq. 5-7
    np.testing.assert_allclose(R, [1.0, 0.25, 0.0])
    np.testing.assert_allclose(episodic_modulation(R), [0.0, 0.75, 1.0])  # eq. 5-9


# --------------------------------------------------------------------------- the interface


def test_every_scheme_has_one_call_shape():
    """step(pre, post, feedback) -> (m, pre, post, has); end_episode(mask, returns) -> m;
    reset(mask): the same calls for every registered scheme, built by the registry."""
    from hebbrun.core.declarations import Feedback, Signals
    from hebbrun.modulation import MODULATIONS, build_modulation

    B = 3
    car = env_declaration(OmegaConf.create({"name": "car_track"})).with_data(walls=WALLS)
    cartpole = env_declaration(OmegaConf.create({"name": "cartpole"}))
    y = np.full((B, 11), 0.2)
    signals = Signals(observation=y, speed=np.full((B, 2), 3.0), heading=np.full(B, 100.0),
                      feeler_wall=np.zeros(B, dtype=np.int64))
    feedback = Feedback(signals, signals, reward=np.ones(B))
    pre, post = np.full((B, 5), 0.5), np.full((B, 1), 0.7)
    for name, cls in MODULATIONS.items():
        env = car if cls.fits(car) else cartpole
        cfg = validate_node("modulation", OmegaConf.create({"name": name}))
        scheme = build_modulation(cfg, ModulationContext(B, env, 5, 1))
        fb = feedback if env is car else Feedback(Signals(np.zeros((B, 4))),
                                                  Signals(np.zeros((B, 4))), np.ones(B))
        for _ in range(3):
            m, p, q, has = scheme.step(pre, post, fb)
            assert m.shape == (B,) and p.shape == (B, 5) and q.shape == (B, 1)
            assert has.shape == (B,) and has.dtype == bool
        assert scheme.end_episode(np.ones(B, bool), np.full(B, 50.0)).shape == (B,)
        scheme.reset(np.array([True, False, True]))


def test_wall_avoidance_gets_the_walls_when_built():
    scheme = wall_avoidance(WallAvoidanceConfig(), 2)
    np.testing.assert_array_equal(scheme.walls, WALLS)
    with pytest.raises(ValueError, match="declares no static"):
        env_declaration(OmegaConf.create({"name": "cartpole"})).with_data(walls=WALLS)


def test_one_beta_function_for_the_sim_and_the_modulation():
    """The sense kernel's feeler angle and the modulation's beta are the one function
    geometry.feeler_wall_angle (bit for bit)."""
    from hebbrun.envs.car_track import CarTrackSim
    from hebbrun.envs.geometry import feeler_wall_angle
    from hebbrun.envs.tracks import load_track

    sim = CarTrackSim(load_track("cross"), 4, 1)
    seen = 0
    for k in range(300):
        sim.step(np.full((4, 1), 0.5 + 0.3 * math.sin(k / 20)))
        wall = sim.feeler_wall
        for b in np.flatnonzero(wall >= 0):
            assert feeler_wall_angle(sim.heading[b], sim.track.walls, wall[b]) == \
                sim.feeler_angle[b]
            seen += 1
    assert seen > 50
