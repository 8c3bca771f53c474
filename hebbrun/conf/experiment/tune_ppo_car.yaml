# @package _global_
# Optuna search of the batched PPO on the car (docs/versus.md), with the budget of
# tune_global_reward: 40 trials (TPE, 10 random start-up trials), every trial the same seeds
# (common random numbers). On the look-alike track `cross`, never the original map the
# versus presets run on. The protocol is versus_car's: crash_count with its reward (eq. 5-1 of
# the state after each move, minus 100 per crash and 7 per blocked tick), steering only
# (controls 1), at most 50 episodes of at most 10,000 ticks.
# The objective is total_crashes:mean (minimised): the crashes of a run up to its first
# crash-free 10,000-tick episode, or over all 50 episodes when it has none (each failed
# episode ends at a crash, so a run without success counts at least 50): unlike
# episodes_to_success or final_laps it needs no run to succeed and drops none that did not.
# A run that learns to stay pressed against a wall crashes little too: check final_laps (and
# the report's stuck share) of the best trial before using it.
# Run it as a multirun (the optional extra: pip install 'hebbrun[tune]'):
#   hebbrun -m experiment=tune_ppo_car
# Each trial is one run folder in results/tune_ppo_car/; the best trial is written to
# results/tune_ppo_car/tune_ppo_car_best.yaml; confirm it on fresh seeds (seed=1).
defaults:
  - override /agent: ppo_car
  - override /modulation: none
  - override /protocol: crash_count
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe

experiment_name: tune_ppo_car
env:
  track: cross
  controls: 1
seed: 0
# >= 5 seeds per trial, batched (one set of tensors for all 5)
repeats: 5
objective: total_crashes:mean
protocol:
  record_repeats: 0
  crash_penalty: 100
  blocked_penalty: 7

hydra:
  sweeper:
    direction: minimize
    study_name: tune_ppo_car
    # hydra.sweeper.storage=sqlite:///study.db keeps the study in a file (resumable, see
    # tune_global_reward)
    n_trials: 40
    n_jobs: 1
    max_failure_rate: 1.0
    sampler:
      seed: 0
      n_startup_trials: 10
    params:
      # SB3's 3e-4 in the middle of two decades
      agent.learning_rate: tag(log, interval(3.0e-5, 3.0e-3))
      # SB3's 0 (no entropy bonus) up to 0.01
      agent.ent_coef: choice(0.0, 0.0003, 0.001, 0.003, 0.01)
      # hidden layers of the actor and of the critic (equal: one fused network pass)
      agent.net_arch_pi: choice([32, 32], [64, 64], [128, 128])
      agent.net_arch_vf: choice([32, 32], [64, 64], [128, 128])
      # ticks per rollout (one car per seed) and minibatch size
      agent.n_steps: choice(256, 512, 1024, 2048)
      agent.batch_size: choice(32, 64, 128, 256)
      agent.gamma: choice(0.95, 0.98, 0.99, 0.995)
      agent.normalize_reward: choice(true, false)
      agent.clip_grad: choice(joint, separate)
