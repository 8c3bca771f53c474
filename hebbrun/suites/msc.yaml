# Report suite: the MSc thesis "Hebbian learning with global rewards" (novelty-RAAHN and the
# global-reward method), ../shared/seeds/msc-thesis-hebbian-global-rewards.txt.
#
# Each experiment names a Hydra experiment preset (conf/experiment/<name>.yaml), the extra
# overrides per scale, and the published reference values our numbers are set beside.
# `make reports SCALE=smoke` runs every experiment as
#   hebbrun experiment=<name> <scales[smoke]...> experiment_name=<name>_smoke
# when results/<name>_smoke/ has no complete run yet, then renders results/reports/msc_smoke/.
#
# Published values: `arms` are the arms whose pooled values the `statistic` (mean | min |
# max) is taken over; `value` is the number printed in the thesis; `source` says where.
suite: msc
title: "MSc thesis: reward-modulated Hebbian learning with global rewards"
source: "MSc thesis (msc-thesis-hebbian-global-rewards.txt)"
experiments:
  - name: laps_original
    protocol: laps
    description: "fresh agent, 10,000 ticks with learning on; laps per run (200 runs)"
    scales:
      full: []
      smoke: ["repeats=20"]
    published:
      - metric: laps
        arms: [hebbian]
        statistic: mean
        value: 9.2
        source: "MSc thesis sec. 2-2-4, reporting [1] (Bowren et al., RAAHN): 200 runs x 10,000 ticks"
      - metric: laps
        arms: [raahn]
        statistic: mean
        value: 8.8
        source: "MSc thesis sec. 2-2-4, reporting [1] (Bowren et al., RAAHN): 200 runs x 10,000 ticks"

  - name: train_eval
    protocol: train_eval
    description: "12,000 ticks training, car reset, 10,000 ticks learning off; eval laps (10 runs)"
    scales:
      full: []
      smoke: ["repeats=4"]
    published:
      - metric: eval_laps
        arms: [hebbian]
        statistic: mean
        value: 9.86
        source: "MSc thesis sec. 2-2-4 (own experiment, 10 runs)"
      - metric: eval_laps
        arms: [raahn]
        statistic: mean
        value: 9.91
        source: "MSc thesis sec. 2-2-4 (own experiment, 10 runs)"
      - metric: eval_laps
        arms: [raahn]
        statistic: min
        value: 9.81
        source: "MSc thesis sec. 2-2-4: novelty-RAAHN 'performed in the range [9.81-10.04]'"
      - metric: eval_laps
        arms: [raahn]
        statistic: max
        value: 10.04
        source: "MSc thesis sec. 2-2-4: novelty-RAAHN 'performed in the range [9.81-10.04]'"

  - name: convergence
    protocol: convergence
    description: "global reward, 15 episodes x 1,200 ticks, agent kept; mean r_k per episode"
    scales:
      full: []
      smoke: ["repeats=2"]
    # The optimum of eq. 5-1 with d = 1 and s = |(15, 12)| = 19.21: 1.3 + 0.3 * 19.209 = 7.063.
    # The thesis prints "max r_k ~ 6.96" (sec. 5-1-1), an arithmetic slip; Fig. 5-1's line
    # is drawn at the computed 7.063 (results/README.md).
    optimum_reward: 7.0628
    published:
      - metric: final_mean_reward
        arms: [global_reward]
        statistic: mean
        value: 6.9
        source: "MSc thesis sec. 5-1-1 / Fig. 5-1: 'the reward value converges to its optimum of 6.9'"

  - name: crash_count
    protocol: crash_count
    description: "episodes until 10,000 crash-free ticks (<= 50 episodes); 5 runs per arm"
    scales:
      full: []
      smoke: ["repeats=2", "protocol.max_episodes=10"]
    published:
      - metric: final_laps
        arms: [hebbian, raahn]
        statistic: min
        value: 9.64
        source: "MSc thesis sec. 5-1-2 / Fig. 5-3: minimum final performance of novelty-RAAHN and pure Hebbian without crashing (the satisfactory threshold)"
      - metric: final_laps
        arms: [global_reward]
        statistic: mean
        value: 9.73
        source: "MSc thesis sec. 5-1-2 / Fig. 5-3: 'the global reward method achieves a performance of 9.73 on average'"
    # Drawn as the horizontal line of the Fig. 5-3 box plots.
    threshold_laps: 9.64

  - name: cartpole_solve
    protocol: cartpole_solve
    description: "CartPole-v0 until the mean return of 100 episodes >= 195; 10 runs"
    scales:
      full: []
      smoke: ["repeats=2", "protocol.max_episodes=400"]
    published:
      - metric: episodes_to_solve
        arms: [sign_net]
        statistic: mean
        value: 343.3
        source: "MSc thesis sec. 5-2: 'solved in an average of 343.3 episodes' (10 runs, global reward / episodic modulation)"
