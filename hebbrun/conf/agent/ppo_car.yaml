# PPO batched over seeds learning online on the car track (hebbrun/agents/ppo/learner.py): all
# seeds in one set of tensors, fed from the protocol's ticks (one car per seed: n_envs 1), an
# update every n_steps ticks, the protocol's reward (hebbrun/protocols/car_session.py); the
# same settings as agent=ppo_car_sb3 (stable-baselines3, the reference), tuned on the `cross`
# track (docs/versus.md): 512-tick rollouts, the Gaussian's initial SD e^-1 = 0.37 of the
# [0, 1] steering range.
# Every key, its meaning and its default: the schema (BatchedPPOConfig,
# hebbrun/agents/ppo/config.py); this file only selects it and overrides what differs.
defaults:
  - ppo_schema
  - _self_
name: ppo
learning_rate: 3.0e-4
n_envs: 1
n_steps: 512
batch_size: 64
log_std_init: -1.0
