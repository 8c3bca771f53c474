# SAC on the car with the best settings of the first study tune_sac_car (docs/versus.md):
# Optuna TPE (10 random start-up trials, sampler seed 0), 5 seeds per trial on the look-alike
# track `cross`, versus_car's crash_count protocol and reward with at most 10 episodes per
# run, steering only, total_crashes:mean minimised. That study was stopped after 14 of its 40
# trials, on the machine of the earlier recordings. Best trial (number 13): 19.0 crashes per
# run, all 5 runs crash-free after 2-4 episodes (final laps 9.38-10.18). 64-64 networks and a
# gradient step every 2 ticks: about 1/18 of the CPU of agent=sac_car_tuned (the finished
# second study's best), which beat it on 10 fresh seeds (median 9.5 against 26.5 crashes per
# run, Mann-Whitney p = 0.017). The versus presets used these settings until 2026-12-18. The
# algorithm and every key: the schema (SACConfig, hebbrun/agents/sac/config.py); this file
# overrides what differs (64-64 networks, target_entropy auto and normalize_reward false are
# the schema's defaults).
defaults:
  - sac_schema
  - _self_
name: sac
learning_rate: 2.6117697088990787e-3
batch_size: 256
train_freq: 2
ent_coef: auto_0.1
gamma: 0.95
