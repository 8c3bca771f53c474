# stable-baselines3's SAC learning online on the car track, one model per seed
# (hebbrun/agents/sac/sb3.py): the reference of agent=sac_car, with the same settings.
# Every key, its meaning and its default: the schema (SB3SACConfig, hebbrun/agents/sac/config.py);
# this file only selects it.
defaults:
  - sac_sb3_schema
  - _self_
name: sac_sb3
