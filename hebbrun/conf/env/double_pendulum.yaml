# Inverted double pendulum on a cart (hebbrun/envs/double_pendulum/: config.py has the schema).
# Defaults: BSc thesis Table 4 with uniform rods (its printed I = 3.33e-3 contradicts its own
# 0.2 kg, 0.5 m rods; I = m l^2 / 12 = 4.17e-3 here). SI units, angles in radians.
# Every key, its meaning and its default: the schema in that config.py (DoublePendulumConfig);
# this file only selects it.
defaults:
  - double_pendulum_schema
  - _self_
name: double_pendulum
