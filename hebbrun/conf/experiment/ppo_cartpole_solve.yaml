# @package _global_
# PPO (batched over seeds; agent=ppo_sb3 is the stable-baselines3 reference) on the cart-pole solve test, to set beside the Hebbian sign network.
defaults:
  - override /env: cartpole
  - override /agent: ppo
  - override /modulation: none
  - override /protocol: cartpole_solve

experiment_name: ppo_cartpole_solve
repeats: 10
agent:
  n_envs: 4
  n_steps: 128
  batch_size: 128
  learning_rate: 3.0e-4
