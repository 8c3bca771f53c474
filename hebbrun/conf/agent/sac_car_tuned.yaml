# SAC on the car with the best settings of the study tune_sac_car (docs/versus.md): Optuna TPE
# (10 random start-up trials, sampler seed 0), 40 trials of 5 seeds each on the look-alike
# track `cross`, versus_car's crash_count protocol and reward with at most 10 episodes per run,
# steering only, total_crashes:mean minimised; run on the AVX2 AMD EPYC in four sittings
# (resumed from its study file; two trials cut off at a stop count as failed). Best trial
# (number 24): 8.4 crashes per run, all 5 runs crash-free after 2-5 episodes. On 10 fresh seeds
# (root seeds 1 and 2, 5 runs each): median 9.5 crashes per run (range 2-15) against 26.5 for
# agent=sac_car_tuned_small (the first, unfinished study's best; Mann-Whitney p = 0.017) and
# 69.2 (mean, seed 1) for the untuned agent=sac_car. SB3's network and minibatch sizes with a
# gradient step every tick: about 18 times the CPU of sac_car_tuned_small. The algorithm and
# every key: the schema (SACConfig, hebbrun/agents/sac/config.py); this file overrides what
# differs (a gradient step every tick, target_entropy auto and normalize_reward false are the
# schema's defaults).
defaults:
  - sac_schema
  - _self_
name: sac
learning_rate: 5.079726422202775e-4
batch_size: 256
ent_coef: auto_0.1
gamma: 0.995
net_arch: [256, 256]
