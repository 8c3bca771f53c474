"""Physics and API of the double pendulum on a cart (BSc thesis sec. 4; docs/model.md)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import hebbrun  # noqa: F401  (registers the envs)
from hebbrun.core.config import ConfigError
from hebbrun.envs.double_pendulum import (
    ENV_ID,
    DoublePendulumCartEnv,
    DoublePendulumConfig,
    DoublePendulumDynamics,
    DoublePendulumVectorEnv,
)

MODEL = DoublePendulumDynamics()


def lagrangian(q: np.ndarray, qd: np.ndarray, m_c=1.0, m=0.2, length=0.5, g=9.81) -> float:
    """L = T - V written independently from the rods' centre-of-mass velocities."""
    x, th, ph = q
    xd, thd, phd = qd
    inertia = m * length**2 / 12
    a = length / 2
    v1 = np.array([xd + a * math.cos(th) * thd, -a * math.sin(th) * thd])
    v2 = np.array([xd + length * math.cos(th) * thd + a * math.cos(ph) * phd,
                   -length * math.sin(th) * thd - a * math.sin(ph) * phd])
    kinetic = 0.5 * m_c * xd**2 + 0.5 * m * v1 @ v1 + 0.5 * m * v2 @ v2 \
        + 0.5 * inertia * (thd**2 + phd**2)
    potential = m * g * a * math.cos(th) + m * g * (length * math.cos(th) + a * math.cos(ph))
    return kinetic - potential


def test_lagrangian_residual_vanishes():
    """d/dt dL/dq' - dL/dq = (F, 0, 0) along the model's accelerations (finite differences)."""
    rng = np.random.default_rng(0)
    eps = 1e-5
    for _ in range(5):
        s = rng.uniform(-0.5, 0.5, size=6)
        force = rng.uniform(-10, 10)
        q, qd = s[0::2], s[1::2]
        qdd = MODEL.derivatives(s, force)[1::2]

        def dl_dqd(q_, qd_):
            out = np.zeros(3)
            for i in range(3):
                e = np.zeros(3)
                e[i] = eps
                out[i] = (lagrangian(q_, qd_ + e) - lagrangian(q_, qd_ - e)) / (2 * eps)
            return out

        def dl_dq(q_, qd_):
            out = np.zeros(3)
            for i in range(3):
                e = np.zeros(3)
                e[i] = eps
                out[i] = (lagrangian(q_ + e, qd_) - lagrangian(q_ - e, qd_)) / (2 * eps)
            return out

        h = 1e-4  # time derivative of dL/dq' along (q, q', q'')
        ddt = (dl_dqd(q + h * qd + 0.5 * h * h * qdd, qd + h * qdd)
               - dl_dqd(q - h * qd + 0.5 * h * h * qdd, qd - h * qdd)) / (2 * h)
        residual = ddt - dl_dq(q, qd) - np.array([force, 0.0, 0.0])
        assert np.max(np.abs(residual)) < 1e-4


def mass_matrix(model: DoublePendulumDynamics, s: np.ndarray) -> np.ndarray:
    """M(q) as the dynamics docstring writes it (for the checks below)."""
    b, c = model.h1 * math.cos(s[2]), model.h2 * math.cos(s[4])
    e = model.k * math.cos(s[2] - s[4])
    return np.array([[model.total_mass, b, c], [b, model.j1, e], [c, e, model.j2]])


def test_mass_matrix_matches_energy_and_the_closed_form_solve():
    """T = 1/2 q'^T M(q) q' with the energy's V, and the closed-form (Cramer) accelerations
    solve M(q) q'' = r(q, q', F)."""
    s = np.array([0.3, 0.4, 0.2, -0.5, -0.1, 0.7])
    mass = mass_matrix(MODEL, s)
    qd = s[1::2]
    kinetic = 0.5 * qd @ mass @ qd
    potential = MODEL.energy(s * np.array([1, 0, 1, 0, 1, 0]))
    assert MODEL.energy(s) == pytest.approx(kinetic + potential, rel=1e-12)
    m, force = MODEL, 7.0
    th, thd, ph, phd = s[2], s[3], s[4], s[5]
    r = np.array([force + m.h1 * math.sin(th) * thd**2 + m.h2 * math.sin(ph) * phd**2,
                  m.h1 * m.gravity * math.sin(th) - m.k * math.sin(th - ph) * phd**2,
                  m.h2 * m.gravity * math.sin(ph) + m.k * math.sin(th - ph) * thd**2])
    np.testing.assert_allclose(mass @ MODEL.derivatives(s, force)[1::2], r, rtol=1e-12)


def test_energy_conserved_rk4_at_2ms():
    s = np.array([0.0, 0.0, 0.1, 0.0, -0.1, 0.0])
    e0 = MODEL.energy(s)
    for _ in range(500):  # 1 s
        s = MODEL.step(s, 0.0, 0.002)
    assert abs(MODEL.energy(s) - e0) / abs(e0) < 1e-3


def test_default_substeps_conserve_energy():
    env = DoublePendulumCartEnv()
    s = (0.0, 0.0, 0.1, 0.0, -0.1, 0.0)
    e0 = env.energy(np.array(s))
    for _ in range(50):  # 1 s of 0.02 s control intervals
        s = env.model.step_scalar(s, 0.0, env.tau, env.substeps, env.integrator)
    assert abs(env.energy(np.array(s)) - e0) / abs(e0) < 1e-3


def test_scalar_and_batched_steps_agree():
    s = (0.1, 0.2, 0.05, -0.3, 0.07, 0.4)
    for integrator in ("rk4", "semi_implicit_euler"):
        a = np.array(MODEL.step_scalar(s, 10.0, 0.02, 3, integrator))
        b = MODEL.step(np.array([s, s]), np.array([10.0, 10.0]), 0.02, 3, integrator)
        np.testing.assert_allclose(b, np.stack([a, a]), rtol=1e-12, atol=1e-12)


def test_linear_and_nonlinear_agree_for_small_angles():
    linear = DoublePendulumDynamics(DoublePendulumConfig(dynamics="linear"))
    s = np.array([0.0, 0.01, 0.002, -0.003, 0.001, 0.002])
    for force in (0.0, 10.0, -10.0):
        np.testing.assert_allclose(MODEL.derivatives(s, force), linear.derivatives(s, force),
                                   atol=1e-3 * max(1.0, abs(force)))
    a, b = MODEL.linear_model()
    np.testing.assert_allclose(linear.derivatives(s, 3.0), a @ s + b * 3.0, atol=1e-12)


def test_rest_upright_without_force_stays():
    np.testing.assert_array_equal(MODEL.derivatives(np.zeros(6), 0.0), np.zeros(6))


def test_push_directions():
    d = MODEL.derivatives(np.zeros(6), 10.0)
    assert d[1] > 0  # cart towards +x
    assert d[3] < 0  # lower rod towards -x
    assert d[5] > 0  # upper rod (absolute angle) towards +x


def test_check_env_and_registration():
    env = gym.make(ENV_ID, theta0=0.05, phi0=0.05)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (6,) and obs.dtype == np.float32
    assert abs(obs[2] - 0.05) <= 0.01 + 1e-6 and abs(obs[4] - 0.05) <= 0.01 + 1e-6


def test_termination_and_horizon():
    env = DoublePendulumCartEnv(theta0=0.1, phi0=0.1)
    env.reset(seed=0)
    steps, terminated = 0, False
    while not terminated:
        _, reward, terminated, truncated, _ = env.step(1)
        assert reward == 1.0 and not truncated
        steps += 1
    assert steps < 100
    env = DoublePendulumCartEnv(horizon=5, start_noise=0.0)
    env.reset(seed=0)
    for i in range(5):
        _, _, terminated, truncated, _ = env.step(i % 2)
    assert truncated and not terminated


def test_thesis_bug_freezes_accelerations():
    env = DoublePendulumCartEnv(theta0=0.05, phi0=0.05, thesis_bug=True, start_noise=0.0)
    a = env.derivatives(np.array([0, 0, 0.05, 0, 0.05, 0.0]), 10.0)
    b = env.derivatives(np.array([0, 0, -0.1, 0, 0.1, 0.0]), 10.0)
    np.testing.assert_array_equal(a[1::2], b[1::2])


def test_render_rgb_array():
    env = DoublePendulumCartEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8 and frame.min() < 255


def test_vector_env_matches_single_env():
    batch = DoublePendulumVectorEnv(3, theta0=0.05, phi0=-0.02, autoreset_mode="Disabled")
    batch.reset(seed=0)
    env = DoublePendulumCartEnv(theta0=0.05, phi0=-0.02)
    env.reset()
    env.state = tuple(batch.state[1])
    for i in range(20):
        obs_b, reward_b, term_b, trunc_b, _ = batch.step(np.array([i % 2] * 3))
        obs, reward, term, trunc, _ = env.step(i % 2)
        np.testing.assert_allclose(obs_b[1], obs, rtol=1e-6, atol=1e-6)
        assert term_b[1] == term and trunc_b[1] == trunc and reward_b[1] == reward


def test_make_vec_uses_the_vector_entry_point():
    """gymnasium.make_vec builds the native vector env, with the autoreset mode declared in
    its metadata (gymnasium 1.x) and the env's keyword arguments."""
    venv = gym.make_vec(ENV_ID, 4, vectorization_mode="vector_entry_point", theta0=0.05)
    assert isinstance(venv, DoublePendulumVectorEnv) and venv.num_envs == 4
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.config.theta0 == 0.05
    obs, _ = venv.reset(seed=1)
    assert obs.shape == (4, 6) and obs.dtype == np.float32


def _until_first_end(autoreset_mode: str):
    venv = DoublePendulumVectorEnv(2, autoreset_mode=autoreset_mode, theta0=0.1, phi0=0.1)
    venv.reset(seed=0)
    for _ in range(200):
        obs, reward, terminated, truncated, info = venv.step(np.array([1, 1]))
        if terminated.any():
            return venv, obs, reward, terminated, info
    raise AssertionError("no episode ended")


def test_autoreset_modes_follow_gymnasium():
    """NEXT_STEP resets an ended cart at the next step (reward 0, action ignored); SAME_STEP
    resets it at once and keeps its last observation in infos["final_obs"]; DISABLED waits
    for reset(options={"reset_mask": ...})."""
    venv, _, _, terminated, _ = _until_first_end("NextStep")
    obs, reward, term, trunc, _ = venv.step(np.array([0, 0]))
    assert (reward[terminated] == 0.0).all() and not term[terminated].any()
    assert (venv.steps[terminated] == 0).all()
    np.testing.assert_allclose(obs[terminated][:, 2], 0.1, atol=0.01 + 1e-6)
    venv, obs, _, terminated, info = _until_first_end("SameStep")
    assert info["_final_obs"].tolist() == terminated.tolist()
    for b in np.flatnonzero(terminated):
        assert abs(info["final_obs"][b][2]) > math.radians(12.0) - 0.05 or abs(
            info["final_obs"][b][4]) > math.radians(12.0) - 0.05
        assert abs(obs[b][2] - 0.1) <= 0.01 + 1e-6  # already restarted
    venv, _, _, terminated, _ = _until_first_end("Disabled")
    steps = venv.steps.copy()
    obs, _ = venv.reset(options={"reset_mask": terminated})
    assert (venv.steps[terminated] == 0).all()
    assert (venv.steps[~terminated] == steps[~terminated]).all()


def test_per_cart_seeds_make_start_states_independent_of_batch_mates():
    one = DoublePendulumVectorEnv(3, autoreset_mode="Disabled")
    other = DoublePendulumVectorEnv(3, autoreset_mode="Disabled")
    seeds = [np.random.SeedSequence(7, spawn_key=(i,)) for i in range(3)]
    a, _ = one.reset(seed=seeds)
    b, _ = other.reset(seed=[seeds[0], np.random.SeedSequence(99), seeds[2]])
    np.testing.assert_array_equal(a[[0, 2]], b[[0, 2]])
    assert not np.array_equal(a[1], b[1])


def test_one_formula_for_the_scalar_and_the_batched_step():
    """The one-cart fast path (math) and the batched path (numpy) are the same RK4; they
    agree to the last bits numpy and math may differ in."""
    config = DoublePendulumConfig(theta0=0.05, phi0=0.05)
    model = DoublePendulumDynamics(config)
    s = (0.0, 0.1, 0.05, -0.2, 0.04, 0.3)
    for integrator in ("rk4", "semi_implicit_euler"):
        scalar = s
        batched = np.array([s])
        for _ in range(50):
            scalar = model.step_scalar(scalar, 10.0, 0.02, 4, integrator)
            batched = model.step(batched, np.array([10.0]), 0.02, 4, integrator)
        np.testing.assert_allclose(batched[0], scalar, rtol=1e-12, atol=1e-12)


def test_physical_defaults_live_in_the_config():
    env = DoublePendulumCartEnv()
    assert env.config == DoublePendulumConfig()
    assert env.model.cart_mass == DoublePendulumConfig.cart_mass
    assert env.model.rod_inertia == pytest.approx(0.2 * 0.5**2 / 12)
    assert DoublePendulumDynamics().rod_length == DoublePendulumConfig.rod_length


def test_bad_options_raise_one_line_naming_the_key():
    with pytest.raises(ConfigError, match=r"^env.integrator: 'euler' is not one of"):
        DoublePendulumCartEnv(integrator="euler")
    with pytest.raises(ConfigError, match=r"^env.dynamics: 'chaotic' is not one of"):
        DoublePendulumCartEnv(dynamics="chaotic")
    with pytest.raises(ConfigError, match=r"^env.substeps: must be >= 1"):
        DoublePendulumVectorEnv(2, substeps=0)
    with pytest.raises(ConfigError, match=r"^env.mass: unknown key"):
        DoublePendulumCartEnv(mass=2.0)
