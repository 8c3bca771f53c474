# Report suite: the MSc thesis "Hebbian learning with global rewards" (novelty-RAAHN and the
# global-reward method).
#
# Each experiment names a Hydra experiment preset (conf/experiment/<name>.yaml), the extra
# overrides per scale, and the published reference values our numbers are set beside.
# `make reports SCALE=smoke` runs every experiment as
#   hebbrun experiment=<name> <scales[smoke]...> experiment_name=<name>_smoke seed=<s>
# for each root seed in `seeds[smoke]` (default [0]) that results/<name>_smoke/ has no
# complete run of yet, then renders results/reports/msc_smoke/ (seeds shown and pooled).
#
# Published values: `arms` are the arms whose pooled values the `statistic` (mean | min |
# max) is taken over; `value` is the number printed in the thesis; `source` says where.
# `published_scale`: how the thesis measured them (`runs` per arm, at least, and the config
# keys a run must match, flattened as in config.yaml; agent./modulation./env. keys are checked
# in every arm's resolved config). A run at another scale is reported as "reduced scale, not
# comparable", without the published values.
suite: msc
title: "MSc thesis: reward-modulated Hebbian learning with global rewards"
source: "MSc thesis (msc-thesis-hebbian-global-rewards.txt)"

# Thresholds the report applies, written down once (hebbrun/report reads them from here).
definitions:
  # A car run is stuck when it completes fewer than this many laps in the measured phase
  # (laps: the 10,000-tick run; train_eval: the evaluation phase; crash_count: the final
  # crash-free episode): it stopped moving forward around the track (pinned against a wall or
  # oscillating), as the 4 of 10 stuck runs of the thesis's own code (docs/thesis-notes.md).
  stuck_laps: 1
  # "Failure in completing laps" (MSc sec. 2-2-4 about [1]): fewer than 9 laps in the
  # 10,000-tick laps run.
  failure_laps: 9
  failure_justification: "9 laps are about 93 % of the 9.70 laps a hand-written steering rule (the Braitenberg rule of tests/test_car_track.py) drives in 10,000 ticks on the original map without a crash (docs/sensor-degradation.md); below it a run lost time to crashes, blocked ticks or wandering"
  # Convergence (MSc Fig. 5-1): a run is stuck in an episode when at least this share of the
  # episode's ticks are blocked (blocked_ticks / ticks in episodes.csv: the car touches a wall
  # and does not move). Measured (30 runs, original map, commit 15fcc0e): the last episodes
  # are either 0-3.7 % blocked (mean reward 6.83-7.03) or 17-99 % blocked (3.9-6.2).
  stuck_blocked_share: 0.10
  # Sensor degradation (docs/sensor-degradation.md): the env parameters whose arms form a sweep, the value of
  # the thesis protocol (`baseline`, where the other sweeps sit), and the claim the figure
  # tests. An arm belongs to the sweep of a parameter when every other parameter is at its
  # baseline.
  degradation:
    metric: laps
    parameters:
      env.sensor_length: {baseline: 350, label: "rangefinder length (units)", thesis: 350}
      env.sensor_noise: {baseline: 0.0, label: "sensor noise SD (activation units)"}
      env.dead_sensors: {baseline: [], label: "dead rangefinders (indices)"}
    # The agents the claim compares, per cell: [A, B] pairs of agent names (the report tests
    # A against B: Mann-Whitney on the laps, Fisher on the stuck and failure shares, Holm).
    compare: [[raahn, hebbian]]
    claim: "novelty-Raahn performs better when degrading the quality of the sensors to a certain extent ... if the length of the rangefinders increases, which makes distinguishing different situations more difficult, novelty-Raahn experiences fewer failures in completing laps than Hebbian, because the Hebbian agent is forced to learn from these degraded inputs, whereas novelty-Raahn learns a new representation."
    claim_source: "MSc thesis sec. 2-2-4, about [1] (Bowren et al., RAAHN); lengths measured in the 10,000-tick laps run with learning on"
    note: "global_reward also controls its speed (10-15 units per tick), so it laps more slowly than the full-speed rule even when it drives cleanly: compare its failure share across its own cells, not with the other agents'."
experiments:
  - name: laps_original
    protocol: laps
    description: "fresh agent, 10,000 ticks with learning on; laps per run (200 runs)"
    seeds: {full: [0, 1, 2]}   # one root seed is one draw: the report shows each and pools them
    scales:
      full: []
      smoke: ["repeats=20"]
    published_scale:
      runs: 200
      config: {protocol.ticks: 10000, protocol.learning: true, env.track: raahn}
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
    seeds: {full: [0, 1, 2]}   # one root seed is one draw: the report shows each and pools them
    scales:
      full: []
      smoke: ["repeats=4"]
    published_scale:
      runs: 10
      config: {protocol.train_ticks: 12000, protocol.eval_ticks: 10000, env.track: raahn}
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
    seeds: {full: [0, 1, 2]}   # one root seed is one draw: the report shows each and pools them
    scales:
      full: []
      smoke: ["repeats=2"]
    # The thesis does not say over how many runs Fig. 5-1 averages; 5 as in sec. 5-1-2.
    published_scale:
      runs: 5
      config: {protocol.episodes: 15, protocol.ticks_per_episode: 1200, env.track: raahn}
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
    seeds: {full: [0, 1, 2]}   # one root seed is one draw: the report shows each and pools them
    scales:
      full: []
      smoke: ["repeats=2", "protocol.max_episodes=10"]
    published_scale:
      runs: 5
      config: {protocol.min_ticks: 2500, protocol.success_ticks: 10000, protocol.max_episodes: 50, env.track: raahn}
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
    seeds: {full: [0, 1, 2]}   # one root seed is one draw: the report shows each and pools them
    scales:
      full: []
      smoke: ["repeats=2", "protocol.max_episodes=400"]
    # The thesis states no episode budget; 1,000 is the preset's (a smaller one censors the
    # slow runs and biases the mean of episodes_to_solve down).
    published_scale:
      runs: 10
      config: {protocol.window: 100, protocol.threshold: 195.0, protocol.max_episodes: 1000}
    published:
      - metric: episodes_to_solve
        arms: [sign_net]
        statistic: mean
        value: 343.3
        source: "MSc thesis sec. 5-2: 'solved in an average of 343.3 episodes' (10 runs, global reward / episodic modulation)"

  # Sensor degradation: the claim of sec. 2-2-4 about [1] as three experiments (presets
  # sensor_degradation, sensor_noise, sensor_dead; docs/sensor-degradation.md). The report
  # draws the degradation figure from the arms' resolved env configs (definitions.degradation).
  - name: sensor_degradation
    protocol: laps
    description: "laps protocol (10,000 ticks, learning on) per agent over sensor lengths, sensor noise and dead rangefinders; at least 100 runs per cell"
    scales:
      full: []
      smoke: ["repeats=2", "protocol.ticks=1000"]
    published_scale:
      runs: 100
      config: {protocol.ticks: 10000, protocol.learning: true, env.track: raahn}

  - name: sensor_noise
    protocol: laps
    description: "laps protocol (10,000 ticks, learning on) per agent over sensor noise SD 0-0.3; at least 100 runs per cell"
    published_from: sensor_degradation
    scales:
      full: []
      smoke: ["repeats=2", "protocol.ticks=1000"]

  - name: sensor_dead
    protocol: laps
    description: "laps protocol (10,000 ticks, learning on) per agent with no, one or two dead rangefinders; at least 100 runs per cell"
    published_from: sensor_degradation
    scales:
      full: []
      smoke: ["repeats=2", "protocol.ticks=1000"]
