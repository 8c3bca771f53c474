# SAC on the car with the best settings of the study tune_sac_car (docs/versus.md): Optuna TPE
# (10 random start-up trials, sampler seed 0), 5 seeds per trial on the look-alike track
# `cross`, versus_car's crash_count protocol and reward with at most 10 episodes per run,
# steering only, total_crashes:mean minimised. The study was stopped after 14 of its 40
# trials (a SAC trial costs 1.5-8 CPU-minutes), on the machine of the earlier recordings.
# Best trial (number 13): 19.0 crashes per run, all 5 runs crash-free after 2-4 episodes
# (final laps 9.38-10.18); agent=sac_car, the untuned set-up, is the comparison on fresh seeds
# in docs/versus.md. A second study on another CPU (37 of 40 trials, SAC's values differ
# between CPUs) found trials scoring 8.4 and 9.0; on 10 fresh seeds the first scored a median
# of 9.5 against this one's 26.5 (Mann-Whitney p = 0.017, at about 18x the CPU), the second
# did not hold up on 5. This stays until that study is finished and its best confirmed
# (docs/versus.md). The algorithm and every key: the schema (SACConfig,
# hebbrun/agents/sac/config.py); this file overrides what differs (the trial's 64-64
# networks, target_entropy auto and normalize_reward false are the schema's defaults).
defaults:
  - sac_schema
  - _self_
name: sac
learning_rate: 2.6117697088990787e-3
batch_size: 256
train_freq: 2
ent_coef: auto_0.1
gamma: 0.95
