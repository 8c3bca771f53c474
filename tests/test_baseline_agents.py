"""The non-learning floors ``agent=random`` and ``agent=constant`` on the double pendulum."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from hebbrun.core.config import ConfigError, validate_node
from hebbrun.core.declarations import env_declaration
from hebbrun.core.rng import BatchRNG
from hebbrun.engine.assembly import build_learner, check_pairing
from hebbrun.protocols.drivers import evaluate_episodes, vector_env


def _env(**keys):
    return env_declaration(OmegaConf.create({"name": "double_pendulum", "theta0": 0.05,
                                             "phi0": 0.05, **keys}))


def _build(name, batch=4, env=None, **agent):
    cfg = validate_node("agent", OmegaConf.create({"name": name, **agent}))
    return build_learner(cfg, validate_node("modulation", OmegaConf.create({"name": "none"})),
                         env or _env(), batch, BatchRNG(np.arange(1, batch + 1, dtype=np.uint64)))


def test_constant_pushes_the_same_way_every_step_and_falls():
    learner = _build("constant")
    obs = np.random.default_rng(0).normal(size=(4, 6))
    np.testing.assert_array_equal(learner.act(obs, np.ones(4, bool)), [1, 1, 1, 1])
    np.testing.assert_array_equal(learner.policy(0)(obs[:3]), [1, 1, 1])
    np.testing.assert_array_equal(_build("constant", action=0).policy(2)(obs), [0] * 4)
    result = evaluate_episodes(learner.policy(0), vector_env(_env(), 20), seed=0)
    assert not result["balanced"].any()


def test_random_actions_are_uniform_and_reproducible_per_seed():
    learner = _build("random", batch=2)
    obs = np.zeros((5000, 6))
    first = learner.policy(0)(obs)
    np.testing.assert_array_equal(first, _build("random", batch=2).policy(0)(obs))
    assert not np.array_equal(first, learner.policy(1)(obs))  # another seed, another stream
    assert set(np.unique(first)) == {0, 1}
    assert abs(first.mean() - 0.5) < 0.03  # 5,000 fair draws: SD 0.007
    acts = np.stack([learner.act(obs[:2], np.ones(2, bool)) for _ in range(2000)])
    assert abs(acts.mean() - 0.5) < 0.05


def test_random_lasts_longer_than_the_constant_push_from_the_same_starts():
    venv = vector_env(_env(), 100)
    rand = evaluate_episodes(_build("random").policy(0), venv, seed=0)
    push = evaluate_episodes(_build("constant").policy(0), vector_env(_env(), 100), seed=0)
    assert rand["length"].mean() > push["length"].mean()
    assert not rand["balanced"].any()


def test_constant_action_outside_the_env_is_refused_in_one_line():
    cfg = validate_node("agent", OmegaConf.create({"name": "constant", "action": 2}))
    with pytest.raises(ConfigError) as refused:
        check_pairing(cfg, validate_node("modulation", OmegaConf.create({"name": "none"})),
                      _env())
    assert str(refused.value) == ("agent.action: 2 is not an action of env 'double_pendulum' "
                                  "(0 .. 1)")
