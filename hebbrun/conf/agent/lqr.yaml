# Bang-bang LQR baseline for the pendulum envs (hebbrun/agents/lqr.py): gains of the
# linearised model sampled at the env's tau (discrete Riccati equation by iteration),
# action = sign of the LQR force. No learning: protocols evaluate it only.
# Every key, its meaning and its default: the schema in the module above (LQRConfig);
# this file only selects it.
defaults:
  - lqr_schema
  - _self_
name: lqr
