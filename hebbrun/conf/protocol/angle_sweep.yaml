# Double pendulum start-angle sweep (BSc Tables 5-6; hebbrun/protocols/angle_sweep.py).
# Per arm (one start pair): train, and at each checkpoint record cumulative reward, mean
# episode length, train accuracy (last 100 episodes) and eval accuracy (100 deterministic
# episodes). Non-learning agents (lqr) are evaluated only.
# Every key, its meaning and its default: the schema in the module above (AngleSweepConfig);
# this file only selects it.
defaults:
  - angle_sweep_schema
  - _self_
name: angle_sweep
