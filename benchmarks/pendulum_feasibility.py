"""Which noisy starts of a double-pendulum start pair can be balanced at all (docs/ppo.md).

Not a timing benchmark (``make bench`` runs ``bench_*.py`` only). For one start pair it
reports, on the same ``--starts`` noisy starts (seed 7):

1. bang-bang LQR (the ``lqr`` agent, what ``experiment=lqr_angle_sweep`` evaluates);
2. the same LQR with a continuous force, unbounded and clipped to +-F (not an action the env
   offers: separates "bang-bang" from "force saturation"), with the largest force it asks for;
3. for a random sample of ``--sample`` starts that bang-bang LQR drops, a search over
   open-loop bang-bang schedules for the first 40 steps (+F for k steps, -F for j, +F for l;
   k, j <= 20, l <= 10) followed by bang-bang LQR: a start counts as balanceable if any
   schedule keeps it inside the limits for the whole horizon. This is a lower bound on the
   balanceable share (a richer search, random schedules with up to 6 switches in 60 steps,
   rescued none of the remaining starts it was tried on).

    .venv/bin/python benchmarks/pendulum_feasibility.py --theta0 0.15 --phi0 0.0
"""

from __future__ import annotations

import argparse

import numpy as np

from hebbrun.agents.lqr import LQRConfig, LQRController
from hebbrun.envs.double_pendulum import DoublePendulumCartEnv, DoublePendulumVectorEnv
from hebbrun.envs.double_pendulum.env import is_terminal


def simulate(batch: DoublePendulumVectorEnv, state: np.ndarray, controller: LQRController,
             schedule: np.ndarray | None = None, mode: str = "bang_bang") -> np.ndarray:
    """Balanced mask of ``state`` (N, 6) over the horizon.

    ``schedule`` (N, T) of +1/-1 (force +-F) or 0 (use the controller) overrides the first T
    steps; ``mode`` is ``bang_bang``, ``continuous`` or ``clipped``.
    """
    config, model = batch.config, batch.model
    alive = np.ones(len(state), dtype=bool)
    s = state.copy()
    for t in range(config.horizon):
        u = controller.force(s)
        if mode == "bang_bang":
            u = np.where(u > 0, config.force, -config.force)
        elif mode == "clipped":
            u = np.clip(u, -config.force, config.force)
        if schedule is not None and t < schedule.shape[1]:
            u = np.where(schedule[:, t] == 0, u, config.force * schedule[:, t])
        s = model.step(s, u, config.tau, config.substeps, config.integrator)
        alive &= ~is_terminal(config, s[:, 0], s[:, 2], s[:, 4])
    return alive


def schedules(steps: int = 40) -> np.ndarray:
    rows = set()
    for k in range(21):
        for j in range(21):
            for m in range(0, 11, 2):
                row = np.zeros(steps, dtype=int)
                row[:k], row[k:k + j], row[k + j:k + j + m] = 1, -1, 1
                rows.add(tuple(row))
    return np.array(sorted(rows))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--theta0", type=float, default=0.15)
    parser.add_argument("--phi0", type=float, default=0.0)
    parser.add_argument("--starts", type=int, default=1000)
    parser.add_argument("--sample", type=int, default=150)
    args = parser.parse_args()
    batch = DoublePendulumVectorEnv(args.starts, theta0=args.theta0, phi0=args.phi0)
    batch.reset(seed=7)
    starts = batch.state.copy()
    ctl = LQRController.for_env(DoublePendulumCartEnv(batch.config), LQRConfig())
    pct = lambda mask: 100.0 * float(np.mean(mask))  # noqa: E731
    lqr = simulate(batch, starts, ctl)
    print(f"start ({args.theta0}, {args.phi0}), {args.starts} noisy starts")
    print(f"  bang-bang LQR           {pct(lqr):5.1f} %")
    print(f"  continuous LQR          {pct(simulate(batch, starts, ctl, mode='continuous')):5.1f} %"
          f"  (largest force at the start {np.abs(ctl.force(starts)).max():.1f} N)")
    print(f"  LQR clipped to +-F      {pct(simulate(batch, starts, ctl, mode='clipped')):5.1f} %")
    rng = np.random.default_rng(2)
    sample = rng.choice(args.starts, min(args.sample, args.starts), replace=False)
    cands = schedules()
    feasible = lqr[sample].copy()
    for n, i in enumerate(sample):
        if not feasible[n]:
            feasible[n] = simulate(batch, np.repeat(starts[i:i + 1], len(cands), 0), ctl,
                                   cands).any()
    print(f"  sample of {len(sample)}: bang-bang LQR {pct(lqr[sample]):5.1f} %, "
          f"LQR or a schedule + LQR {pct(feasible):5.1f} % (balanceable, lower bound)")


if __name__ == "__main__":
    main()
