"""Bang-bang LQR baseline: gains, closed-loop stability and balancing."""

from __future__ import annotations

import numpy as np

from hebbrun.agents.lqr import LQRConfig, LQRController, discretise, expm, solve_dare
from hebbrun.envs.double_pendulum import DoublePendulumCartEnv, DoublePendulumVectorEnv
from hebbrun.protocols.drivers import evaluate_episodes


def test_expm_matches_series_of_diagonalisable_matrix():
    rng = np.random.default_rng(0)
    vecs = rng.normal(size=(4, 4))
    vals = np.array([0.5, -2.0, 3.0, 0.1])
    m = vecs @ np.diag(vals) @ np.linalg.inv(vecs)
    expected = vecs @ np.diag(np.exp(vals)) @ np.linalg.inv(vecs)
    np.testing.assert_allclose(expm(m), expected, rtol=1e-9, atol=1e-9)


def test_dare_solution_satisfies_equation():
    env = DoublePendulumCartEnv()
    ad, bd = discretise(*env.model.linear_model(), env.tau)
    q, r = np.diag([1.0, 1, 100, 1, 100, 1]), np.eye(1)
    p = solve_dare(ad, bd, q, r)
    rhs = q + ad.T @ p @ ad - ad.T @ p @ bd @ np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)
    np.testing.assert_allclose(p, rhs, rtol=1e-7, atol=1e-7)


def test_closed_loop_stable_on_linear_model():
    env = DoublePendulumCartEnv()
    ctl = LQRController.for_env(env, LQRConfig())
    assert np.max(np.abs(ctl.closed_loop_eigenvalues)) < 1.0
    ad, _ = ctl.closed_loop
    assert np.max(np.abs(np.linalg.eigvals(ad))) > 1.0  # the open loop is unstable


def test_bang_bang_lqr_balances_small_start():
    batch = DoublePendulumVectorEnv(20, autoreset_mode="Disabled", theta0=0.05, phi0=0.05)
    ctl = LQRController.for_env(DoublePendulumCartEnv(batch.config), LQRConfig())
    result = evaluate_episodes(ctl.act, batch, seed=0)
    assert result["balanced"].all()
    assert (result["length"] == 500).all()


def test_lqr_agent_acts_with_the_controller_of_the_envs_linear_model():
    from omegaconf import OmegaConf

    from hebbrun.core.config import validate_node
    from hebbrun.core.declarations import env_declaration
    from hebbrun.core.rng import BatchRNG
    from hebbrun.engine.assembly import build_learner

    env = env_declaration(OmegaConf.create({"name": "double_pendulum", "theta0": 0.05,
                                            "phi0": 0.05}))
    learner = build_learner(validate_node("agent", OmegaConf.create({"name": "lqr"})),
                            validate_node("modulation", OmegaConf.create({"name": "none"})),
                            env, 3, BatchRNG(np.arange(3, dtype=np.uint64)))
    ctl = LQRController.for_env(DoublePendulumCartEnv(theta0=0.05, phi0=0.05), LQRConfig())
    obs = np.random.default_rng(1).normal(size=(3, 6)) * 0.1
    np.testing.assert_array_equal(learner.act(obs, np.zeros(3, bool)), ctl.act(obs))
    np.testing.assert_array_equal(learner.policy(2)(obs), ctl.act(obs))
    np.testing.assert_array_equal(learner.state_dict()["gain"][1], ctl.gain)
