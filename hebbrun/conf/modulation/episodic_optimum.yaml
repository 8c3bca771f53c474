# Episodic modulation against the optimum (docs/cartpole.md; hebbrun/modulation/episodic.py): m = R - 1 = -(1 - R), R = steps/200
name: episodic
# Steps of a perfect episode: R = steps_alive / perfect_steps (eq. 5-7)
perfect_steps: 200
# m = R - 1: a failed episode is unlearned in proportion to its shortfall, a perfect one is left alone
baseline: optimum
# Unused with baseline optimum (rate of the running_mean baseline)
baseline_rate: 0.1
