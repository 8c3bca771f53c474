# stable-baselines3's SAC learning online on the car track, one model per seed
# (hebbrun/agents/sac/sb3.py): the reference of agent=sac_car, with the same settings (one
# gradient step every 4 ticks; agent.train_freq=1 is SB3's default schedule).
# Every key, its meaning and its default: the schema (SB3SACConfig, hebbrun/agents/sac/config.py);
# this file only selects it and overrides what differs.
defaults:
  - sac_sb3_schema
  - _self_
name: sac_sb3
train_freq: 4
