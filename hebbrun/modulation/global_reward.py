"""Global-reward modulation (MSc thesis, chapter 3, eqs. 3-1 .. 3-6).

On the car (particular reward eq. 5-1) it drives the convergence experiment (secs. 5-1 and
5-1-1, Fig. 5-1) and the global-reward arm of the crash experiment (sec. 5-1-2, Figs. 5-2
and 5-3); on cart-pole it uses eqs. 5-5, 5-6 (sec. 5-2).

The particular reward r_k is a function of the state observed at tick k. The global reward
R_k^N = (1/N) sum_{i=k}^{k+N-1} r_i (eq. 3-1) increases from k to k+1 by (r_{k+N} - r_k)/N,
so the sample (x_k, u_k) of tick k gets the modulation (eqs. 3-3, 3-6)

    m_k = tanh(gamma * (r_{k+N} - r_k) / N)

and its Hebbian update (eq. 3-4, with the eq. 2-12 rule) is applied at tick k+N, when
r_{k+N} has been observed: :class:`DelayedCredit` holds the last N samples.

Choices (documented, tested):

- r_k is computed at observation time from the observation y_k and the speed the car has
  at that moment (the state "observed at tick k"); at tick j the pending sample j-N is
  credited with r_j - r_{j-N}, in the modulation step of tick j (after the env step).
- Pending samples at an episode end (car reset) are **discarded**: r_{k+N} would belong to
  another episode. The first N ticks of an episode therefore learn nothing.
- ``reward: auto`` picks the env's first particular reward (``EnvDeclaration.rewards``): eq. 5-1
  on the car, eqs. 5-5/5-6 on cart-pole. Both credits work on every env (on cart-pole,
  ``immediate`` takes r_{k+1} of the state after the step).
- Eq. 5-5 prints r_k = -sqrt(w_r^T x_k), which is undefined for negative w_r^T x_k; the
  thesis code (cartpole.py ``p_reward``) and the text ("Euclidean distance of the weighted
  state") use r_k = -||w_r (.) x_k||_2, which is what :func:`state_norm_reward` computes.
- The appendix's ``wall_avoidance2`` (what its ``convergence_test`` ran) and Algorithm 2
  differ: R is the *trailing* mean of the last N particular rewards r measured after each
  move, and the current sample is learned at once with m_k = R_{k+1} - R_k =
  (r_{k+1} - r_{k+1-N}) / N (here r_{k+1} is the reward of the state after the move of
  tick k). Its ``np.tanh(10*x)`` is overwritten by the plain x on the next line, so the
  code's m is linear with gain 1. ``credit: delayed`` (default) follows eqs. 3-1..3-4 as
  printed; ``credit: immediate`` is the code's / Algorithm 2's credit
  (:class:`ImmediateCredit`; with ``gain: 1`` it is the code's m within tanh's curvature,
  |x| < 0.3 here).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from hebbrun.core.config import ConfigError, bounded, did_you_mean
from hebbrun.core.declarations import REAL_TIME
from hebbrun.modulation.base import Credit, Modulation, ModulationContext, register_modulation
from hebbrun.modulation.rewards import (
    EQ_5_1_DISTANCE_WEIGHT,
    EQ_5_1_SPEED_WEIGHT,
    PARTICULAR_REWARDS,
)


@dataclass
class GlobalRewardConfig:
    """Schema of ``conf/modulation/global_reward.yaml``."""

    name: str = "global_reward"
    #: particular reward: auto | distance_speed (eq. 5-1) | front_distance (eq. 3-5) |
    #: state_norm (eq. 5-5) | a registered plugin reward (hebbrun.modulation.rewards)
    reward: str = "auto"
    #: N, the horizon of the global reward (eq. 3-1); sample k is updated at tick k+N
    horizon: int = bounded(5, min=1)
    #: gamma, gain of the tanh regularisation (eq. 3-6)
    gain: float = 2.0
    #: delayed (eqs. 3-1..3-4: sample k learned at k+N with r_{k+N} - r_k) | immediate
    #: (appendix wall_avoidance2 / Algorithm 2: sample k learned at once with the change of
    #: the trailing mean, r_{k+1} - r_{k+1-N}, r measured after the move)
    credit: Literal["delayed", "immediate"] = "delayed"
    #: eq. 5-1 weight of the front distance d_k = 1 - y_k[5]
    distance_weight: float = EQ_5_1_DISTANCE_WEIGHT
    #: eq. 5-1 weight of the speed s_k = |(speed_x, speed_y)|
    speed_weight: float = EQ_5_1_SPEED_WEIGHT
    #: eq. 5-6 weights w_r of the cart-pole state (x, x_dot, theta, theta_dot)
    state_weights: list[float] = field(default_factory=lambda: [0.1, 0.1, 1.3, 0.1])


def global_reward(rewards: np.ndarray) -> np.ndarray:
    """Eq. 3-1: R_k^N = (1/N) sum_{i=k}^{k+N-1} r_i for a window of N rewards on the last axis."""
    return np.mean(rewards, axis=-1)


def global_reward_modulation(r_later: np.ndarray, r_now: np.ndarray, horizon: int,
                             gain: float) -> np.ndarray:
    """Eqs. 3-3 and 3-6: m_k = g((r_{k+N} - r_k) / N) with g(x) = tanh(gamma x)."""
    return np.tanh(gain * (r_later - r_now) / horizon)


def resolve_reward(cfg: Any, env) -> str:
    """The particular reward of ``cfg.reward`` on ``env`` (an EnvDeclaration): ``auto`` is the
    env's first reward (eq. 5-1 on the car, eq. 5-5 on cart-pole)."""
    return env.rewards[0] if cfg.reward == "auto" else cfg.reward


class DelayedCredit:
    """The N pending samples of the N-step delayed credit (eq. 3-4), for B seeds.

    Sample j is stored at ring slot j mod N; at tick j the slot holds sample j-N, which is
    returned (with its modulation) before sample j overwrites it.

    Args:
        cfg: the :class:`GlobalRewardConfig` (its ``horizon`` N and ``gain`` gamma).
        batch_size: B. n_pre, n_post: the sample's presynaptic and postsynaptic sizes.
    """

    def __init__(self, cfg: GlobalRewardConfig, batch_size: int, n_pre: int,
                 n_post: int) -> None:
        self.horizon, self.gain = cfg.horizon, cfg.gain
        n = self.horizon
        self.pre = np.zeros((n, batch_size, n_pre))
        self.post = np.zeros((n, batch_size, n_post))
        self.reward = np.zeros((n, batch_size))
        self.valid = np.zeros((n, batch_size), dtype=bool)
        self.position = 0
        self.modulation = np.zeros(batch_size)

    def step(self, pre: np.ndarray, post: np.ndarray, reward: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Push sample j (pre, post, r_j) and return the due sample j-N.

        Returns:
            (m, pre_due, post_due, due): m (B,) = tanh(gamma (r_j - r_{j-N}) / N) where a
            sample is due, 0 elsewhere; the due sample's pre/post (B, .) (copies); due (B,).
        """
        slot = self.position
        due = self.valid[slot].copy()
        pre_due = self.pre[slot].copy()
        post_due = self.post[slot].copy()
        m = global_reward_modulation(reward, self.reward[slot], self.horizon, self.gain)
        self.modulation = np.where(due, m, 0.0)
        self.pre[slot] = pre
        self.post[slot] = post
        self.reward[slot] = reward
        self.valid[slot] = True
        self.position = (slot + 1) % self.horizon
        return self.modulation, pre_due, post_due, due

    def credit(self, pre: np.ndarray, post: np.ndarray, feedback, reward_fn) -> Credit:
        """Eq. 3-4: r_k of the state observed at tick k (``feedback.before``); the sample of
        tick k-N is due."""
        return self.step(pre, post, reward_fn(feedback.before))

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Discard the pending samples of the masked seeds (see the module docstring)."""
        mask = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self.valid[:, mask] = False
        self.modulation[mask] = 0.0


class ImmediateCredit:
    """``credit: immediate``: the appendix code's global-reward credit, for B seeds.

    Each tick gets r_{k+1}, the particular reward of the state *after* the move of tick k,
    and returns the modulation of the current sample (x_k, u_k):
    m_k = tanh(gamma (r_{k+1} - r_{k+1-N}) / N), the increase of the trailing global
    reward R = mean of the last N rewards; 0 until N earlier rewards of the episode exist.
    The sample is learned at once (no pending samples).

    Args:
        cfg: the :class:`GlobalRewardConfig` (its ``horizon`` N and ``gain`` gamma).
        batch_size: B.
    """

    def __init__(self, cfg: GlobalRewardConfig, batch_size: int) -> None:
        self.horizon, self.gain = cfg.horizon, cfg.gain
        self.reward = np.zeros((self.horizon, batch_size))
        self.valid = np.zeros((self.horizon, batch_size), dtype=bool)
        self.position = 0
        self.modulation = np.zeros(batch_size)

    def step(self, reward_after: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Push r_{k+1}; returns (m (B,), has_modulation (B,)) for the current sample."""
        slot = self.position
        ok = self.valid[slot].copy()
        m = global_reward_modulation(reward_after, self.reward[slot], self.horizon, self.gain)
        self.modulation = np.where(ok, m, 0.0)
        self.reward[slot] = reward_after
        self.valid[slot] = True
        self.position = (slot + 1) % self.horizon
        return self.modulation, ok

    def credit(self, pre: np.ndarray, post: np.ndarray, feedback, reward_fn) -> Credit:
        """r_{k+1} of the state after the move (``feedback.after``); the current sample."""
        m, ok = self.step(reward_fn(feedback.after))
        return m, pre, post, ok

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Forget the reward history of the masked seeds (a new episode)."""
        mask = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self.valid[:, mask] = False
        self.modulation[mask] = 0.0


def make_credit(cfg: GlobalRewardConfig, batch_size: int, n_pre: int,
                n_post: int) -> DelayedCredit | ImmediateCredit:
    """The credit assignment named by ``cfg.credit`` (delayed | immediate)."""
    if cfg.credit == "immediate":
        return ImmediateCredit(cfg, batch_size)
    return DelayedCredit(cfg, batch_size, n_pre, n_post)


@register_modulation
class GlobalRewardModulation(Modulation):
    """The global-reward modulation of a batch: the particular reward of ``cfg.reward`` on
    the env and the credit assignment of ``cfg.credit`` (see the module docstring)."""

    name = "global_reward"
    config_class = GlobalRewardConfig
    kind = REAL_TIME

    def __init__(self, cfg, context: ModulationContext) -> None:
        super().__init__(cfg, context)
        cfg = self.cfg  # the GlobalRewardConfig instance
        self.reward = PARTICULAR_REWARDS[resolve_reward(cfg, context.env)].build(cfg)
        self.credit_assignment = make_credit(cfg, self.batch_size, context.n_pre,
                                             context.n_post)

    @classmethod
    def fits(cls, env) -> bool:
        return super().fits(env) and bool(env.rewards)  # some particular reward is defined

    @classmethod
    def check(cls, cfg, env, where: str) -> None:
        reward = resolve_reward(cfg, env)
        if reward not in PARTICULAR_REWARDS:
            known = ["auto", *PARTICULAR_REWARDS]
            raise ConfigError(f"{where}.reward: '{reward}' is not one of "
                              f"{', '.join(repr(name) for name in known)}"
                              f"{did_you_mean(reward, known)}")
        if not PARTICULAR_REWARDS[reward].applies_to(reward, env):
            defined = [name for name, r in PARTICULAR_REWARDS.items() if r.applies_to(name, env)]
            raise ConfigError(f"{where}.reward: '{reward}' does not apply to env '{env.name}' "
                              f"(use auto or {', '.join(defined) or 'no reward'})")
        missing = set(PARTICULAR_REWARDS[reward].signals) - env.signals
        if missing:
            raise ConfigError(f"{where}.reward: '{reward}' reads {', '.join(sorted(missing))}, "
                              f"which env '{env.name}' does not provide")
        problem = PARTICULAR_REWARDS[reward].check(cfg, env)
        if problem:
            raise ConfigError(f"{where}.{problem}")

    def step(self, pre: np.ndarray, post: np.ndarray, feedback) -> Credit:
        return self.credit_assignment.credit(pre, post, feedback, self.reward)

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Discard the pending samples / reward history of the masked seeds (new episode)."""
        self.credit_assignment.reset(mask)
