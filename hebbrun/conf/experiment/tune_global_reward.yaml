# @package _global_
# Optuna search of the global-reward method on the convergence protocol (MSc 5-1, Fig. 5-1):
# eta (agent.learning_rate), gamma (modulation.gain, eq. 3-6) and N (modulation.horizon,
# eq. 3-1); the objective is the protocol's final_mean_reward:mean (the mean particular reward
# of the last episode, optimum 7.063), maximised. Needs the optional extra (pip install
# 'hebbrun[tune]'); run it as a multirun:
#   hebbrun -m experiment=tune_global_reward
# Each trial is one run folder in results/tune_global_reward/; `hebbrun-report
# results/tune_global_reward` draws the objective against each parameter.
defaults:
  - override /agent: global_reward
  - override /modulation: global_reward
  - override /protocol: convergence
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe

experiment_name: tune_global_reward
# the convergence preset's global_reward arm, as the one top-level arm (named global_reward,
# as there, so the default parameters give that arm's numbers): the original map, 2 controls
env:
  track: raahn
  controls: 2
# Every trial uses the same seeds (common random numbers: trials differ only in their
# parameters). 30 repeats as in the convergence preset: a run's outcome is bimodal (about a
# third spend part of the last episode against a wall), so the 95 % interval of a mean of 30
# is still about +-0.4 (measured at the defaults: 6.30 [5.93, 6.68]); fewer repeats would
# leave the search chasing noise. Confirm the best trial on fresh seeds (seed=1).
seed: 0
repeats: 30
objective: final_mean_reward:mean

hydra:
  sweeper:
    direction: maximize
    study_name: tune_global_reward
    # storage: null keeps the study in memory; hydra.sweeper.storage=sqlite:///study.db keeps
    # it in a file, and the same command resumes it with n_trials more trials (no trial drawn
    # twice: the sampler is reseeded from its seed and the trials stored); the best trial is
    # written to results/tune_global_reward/tune_global_reward_best.yaml
    # 40 trials: TPE's 10 random start-up trials, then 30 guided by them (about 10 per
    # parameter); one trial (30 repeats x 15 episodes x 1,200 ticks, batched) takes about
    # 13 s on one core, so the study takes about 10 minutes.
    n_trials: 40
    # trials one after another: each informs the next (raise it with a parallel launcher)
    n_jobs: 1
    # a failed trial (a job error) is marked failed and the study goes on; the failed trials
    # are listed when it ends (hebbrun.engine.multirun)
    max_failure_rate: 1.0
    sampler:
      seed: 0
      n_startup_trials: 10
    params:
      # eta = 1.0 in the thesis (eq. 2-12): a decade either way, on a log scale
      agent.learning_rate: tag(log, interval(0.1, 10.0))
      # gamma = 2 in the thesis (sec. 5-1-1): from nearly linear to saturating tanh
      modulation.gain: tag(log, interval(0.2, 20.0))
      # N = 5 in the thesis: 1 (next-tick credit, as [1]) to 20 (the thesis warns that a long
      # horizon loses causality; the first N ticks of each episode learn nothing)
      modulation.horizon: range(1, 20)
