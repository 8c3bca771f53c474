# @package _global_
# BSc Tables 5-6 with the thesis's PPO settings (conf/agent/ppo_seed.yaml), same budget rule
# as ppo_angle_sweep (the thesis ran 10^4 episodes of its buggy env, which end after a few
# steps; with correct physics 10^4 episodes do not fit, so the step budget ends training).
defaults:
  - override /env: double_pendulum
  - override /agent: ppo_seed
  - override /modulation: none
  - override /protocol: angle_sweep
experiment_name: ppo_angle_sweep_thesis
repeats: 1
protocol:
  max_steps: 15000            # ~250 steps/s: 7 pairs in ~10 min (docs/ppo.md)
  stop_at_train_accuracy: 100
arms:
  theta0.05_phi0.05: {env: {theta0: 0.05, phi0: 0.05}}
  theta0.10_phi0.10: {env: {theta0: 0.10, phi0: 0.10}}
  theta0.15_phi0.15: {env: {theta0: 0.15, phi0: 0.15}}
  theta0.05_phi0.10: {env: {theta0: 0.05, phi0: 0.10}}
  theta0.10_phi0.05: {env: {theta0: 0.10, phi0: 0.05}}
  theta0.00_phi0.15: {env: {theta0: 0.00, phi0: 0.15}}
  theta0.15_phi0.00: {env: {theta0: 0.15, phi0: 0.00}}
