# PPO on the car with the best settings of the study tune_ppo_car (docs/versus.md): 40 trials
# (Optuna TPE, 10 random start-up trials, sampler seed 0) x 5 seeds on the look-alike track
# `cross`, versus_car's crash_count protocol and reward, steering only, total_crashes:mean
# minimised. Best trial (number 33): 102.8 crashes per run, all 5 runs crash-free after 4-6
# episodes (final laps 9.36-10.61); agent=ppo_car_normalized, the untuned set-up, is the
# comparison on fresh seeds in docs/versus.md. The algorithm and every key: the schema
# (BatchedPPOConfig, hebbrun/agents/ppo/config.py); this file overrides what differs (the
# trial's n_steps 256, batch_size 256 and critic 64-64 are the schema's defaults).
defaults:
  - ppo_schema
  - _self_
name: ppo
n_envs: 1
log_std_init: -1.0
learning_rate: 1.0542954741874183e-3
gamma: 0.98
ent_coef: 0.001
net_arch_pi: [128, 128]
normalize_reward: true
clip_grad: separate
