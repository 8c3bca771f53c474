# PPO of stable-baselines3 (the reference of agent=ppo_car) learning online on the car track
# (hebbrun/agents/ppo_sb3/online.py): one SB3 model per seed
# fed from the protocol's ticks (one env per seed: n_envs 1), SB3's train() every n_steps
# ticks, the protocol's reward (hebbrun/protocols/car_session.py). Tuned on the `cross` track
# (docs/versus.md): 512-tick rollouts (2048: too few updates in 100k ticks; 256: faster but
# less stable), the Gaussian's initial SD e^-1 = 0.37 of the [0, 1] steering range.
# Every key, its meaning and its default: the schema (PPOConfig, hebbrun/agents/ppo_sb3/config.py);
# this file only selects it and overrides what differs.
defaults:
  - ppo_sb3_schema
  - _self_
name: ppo_sb3
learning_rate: 3.0e-4
n_envs: 1
n_steps: 512
batch_size: 64
log_std_init: -1.0
