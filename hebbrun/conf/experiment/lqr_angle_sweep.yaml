# @package _global_
# Bang-bang LQR on the seven start pairs: evaluation only (100 episodes per pair). Shows
# which start pairs can be balanced at all with +-10 N inside the 12-degree limits.
defaults:
  - override /env: double_pendulum
  - override /agent: lqr
  - override /modulation: none
  - override /protocol: angle_sweep
experiment_name: lqr_angle_sweep
repeats: 1
arms:
  theta0.05_phi0.05: {env: {theta0: 0.05, phi0: 0.05}}
  theta0.10_phi0.10: {env: {theta0: 0.10, phi0: 0.10}}
  theta0.15_phi0.15: {env: {theta0: 0.15, phi0: 0.15}}
  theta0.05_phi0.10: {env: {theta0: 0.05, phi0: 0.10}}
  theta0.10_phi0.05: {env: {theta0: 0.10, phi0: 0.05}}
  theta0.00_phi0.15: {env: {theta0: 0.00, phi0: 0.15}}
  theta0.15_phi0.00: {env: {theta0: 0.15, phi0: 0.00}}
