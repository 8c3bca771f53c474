# SAC batched over seeds learning online on the car track (hebbrun/agents/sac/learner.py, the
# algorithm in hebbrun/rl/sac.py): stable-baselines3's SAC (twin critics, target networks,
# learned entropy coefficient, a replay buffer per seed) for all seeds in one set of tensors,
# fed from the protocol's ticks and its reward. 64-64 networks and minibatches of 64 (SB3's
# defaults 256-256 / 256 cost some 60 times the arithmetic per gradient step), one gradient
# step per tick (SB3's default train_freq), the last 100,000 ticks in the replay buffer.
# Every key, its meaning and its default: the schema (SACConfig, hebbrun/agents/sac/config.py);
# this file only selects it.
defaults:
  - sac_schema
  - _self_
name: sac
