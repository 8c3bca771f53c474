# Episodic modulation against the optimum (docs/cartpole.md; hebbrun/modulation/episodic.py): m = R - 1 = -(1 - R), R = steps/200
# Every key, its meaning and its default: the schema in the module above (EpisodicConfig);
# this file only selects it and overrides what differs.
defaults:
  - episodic_schema
  - _self_
name: episodic
# m = R - 1: a failed episode is unlearned in proportion to its shortfall, a perfect one is left alone
baseline: optimum
