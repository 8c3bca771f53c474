# @package _global_
# Optuna search of the batched SAC on the car (docs/versus.md), with the budget and set-up of
# tune_ppo_car (and so of tune_global_reward): 40 trials (TPE, 10 random start-up trials),
# 5 seeds per trial, every trial the same seeds, on the look-alike track `cross` (never the
# original map), versus_car's crash_count protocol and reward (eq. 5-1 minus 100 per crash and
# 7 per blocked tick), steering only (controls 1). Objective total_crashes:mean, minimised
# (see tune_ppo_car: censoring-safe; check final_laps of the best trial).
# Run it as a multirun (the optional extra: pip install 'hebbrun[tune]'):
#   hebbrun -m experiment=tune_sac_car
# The best trial is written to results/tune_sac_car/tune_sac_car_best.yaml.
defaults:
  - override /agent: sac_car
  - override /modulation: none
  - override /protocol: crash_count
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe

experiment_name: tune_sac_car
env:
  track: cross
  controls: 1
seed: 0
repeats: 5
objective: total_crashes:mean
protocol:
  record_repeats: 0
  # 10 episodes per run instead of versus_car's 50: a SAC gradient step costs about 5x a PPO
  # tick, and a run that never succeeds would drive 500,000 ticks (up to an hour per trial at
  # one step per tick); SAC reaches its crash-free episode after a median 22,500 ticks in
  # versus_car, well inside 10 episodes. A trial's objective is then its crashes in <= 10 episodes.
  max_episodes: 10
  crash_penalty: 100
  blocked_penalty: 7

hydra:
  sweeper:
    direction: minimize
    study_name: tune_sac_car
    n_trials: 40
    n_jobs: 1
    max_failure_rate: 1.0
    sampler:
      seed: 0
      n_startup_trials: 10
    params:
      # SB3's 3e-4 in the middle of two decades
      agent.learning_rate: tag(log, interval(3.0e-5, 3.0e-3))
      # the entropy coefficient: learned from 1 (SB3's auto), from 0.1 or from 0.01
      agent.ent_coef: choice(auto, auto_0.1, auto_0.01)
      # the entropy it is driven towards: SB3's -1 per action (auto), higher or lower
      agent.target_entropy: choice(auto, "-0.5", "-2.0")
      # hidden layers of the actor and of each critic
      agent.net_arch: choice([64, 64], [128, 128], [256, 256])
      agent.batch_size: choice(64, 128, 256)
      agent.gamma: choice(0.95, 0.98, 0.99, 0.995)
      agent.normalize_reward: choice(true, false)
      # ticks between gradient steps (one step each): the update-to-data ratio, 1 to 1/4
      agent.train_freq: choice(1, 2, 4)
