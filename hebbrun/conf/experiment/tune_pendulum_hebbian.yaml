# @package _global_
# Optuna search of the Hebbian car structure on the double pendulum (angle_sweep), with the
# budget PPO's tuning on this pendulum had (docs/ppo.md: 8 settings, at most 3 seeds each,
# about 11M env steps in all): 8 trials x 3 seeds x at most 500,000 steps (12M steps).
# The learner is versus_pendulum's car_structure_bias arm: novelty-RAAHN with a bias input
# (agent.bias_input: true) and the real-time global reward of eqs. 5-5/5-6 on the 6-dim state
# (both angles weighted 1.3 as cart-pole's). Searched: eta (agent.learning_rate, eq. 2-12),
# gamma (modulation.gain, eq. 3-6), N (modulation.horizon, eq. 3-1) and how the last samples
# before a fall are credited (modulation.credit): delayed (eqs. 3-1..3-4: the N samples
# pending at the fall are discarded, so the fall itself is never learned from) or immediate
# (the appendix code: each sample learned at once with r_{k+1} of the state after its move,
# so the last sample is credited with the fall state's reward). Start pair (0.10, 0.10), the
# middle pair of versus_pendulum (PPO's learning rate was chosen there too). The objective is
# the protocol's own: final_eval_accuracy:mean (% of 100 noise-free evaluation episodes that
# balanced for the whole 500 steps), maximised. Confirm the best trial on fresh seeds
# (seed=1) and put it in versus_pendulum's *_bias arms. Needs the optional extra
# (pip install 'hebbrun[tune]'); run it as a multirun:
#   hebbrun -m experiment=tune_pendulum_hebbian
# Each trial is one run folder in results/tune_pendulum_hebbian/; `hebbrun-report
# results/tune_pendulum_hebbian` draws the objective against each parameter.
defaults:
  - override /env: double_pendulum
  - override /agent: raahn
  - override /modulation: global_reward
  - override /protocol: angle_sweep
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe

experiment_name: tune_pendulum_hebbian
env:
  theta0: 0.10
  phi0: 0.10
agent:
  bias_input: true
modulation:
  state_weights: [0.1, 0.1, 1.3, 0.1, 1.3, 0.1]
protocol:
  max_steps: 500000
  # PPO's step budget per run: the pendulum episodes of this learner last 5-11 steps, so at
  # the protocol's default of 10,000 episodes a run would end after about 60,000 steps; with
  # 100,000 the 500,000-step budget ends a run, as it does PPO's (docs/versus.md: every run
  # of the study stopped at 500,000 steps, after 73,301-96,350 episodes)
  max_episodes: 100000
  stop_at_train_accuracy: 100
# common random numbers: every trial runs the same 3 seeds
seed: 0
repeats: 3
objective: final_eval_accuracy:mean

hydra:
  sweeper:
    direction: maximize
    study_name: tune_pendulum_hebbian
    # storage: null keeps the study in memory; hydra.sweeper.storage=sqlite:///study.db keeps
    # it in a file and the same command resumes it (see tune_global_reward)
    # 8 trials, PPO's budget; with fewer trials than TPE's start-up count every trial is a
    # random draw from the ranges below (a larger budget, n_trials=40, lets TPE guide)
    n_trials: 8
    n_jobs: 1
    max_failure_rate: 1.0
    sampler:
      seed: 0
      n_startup_trials: 10
    params:
      # eta = 1.0 in the thesis (eq. 2-12): a decade either way, on a log scale
      agent.learning_rate: tag(log, interval(0.1, 10.0))
      # gamma = 2 in the thesis (sec. 5-1-1); |m| had a median of 0.035 at the defaults,
      # below the weight noise's SD of 0.058, so the range reaches a gain of 200
      modulation.gain: tag(log, interval(0.2, 200.0))
      # N = 5 in the thesis: 1 (next-step credit) to 20 (a pendulum episode of the untuned
      # learner lasts about 10 steps: a long horizon leaves most samples uncredited)
      modulation.horizon: range(1, 20)
      modulation.credit: choice(delayed, immediate)
